// A virtual bus of AX-18A servos on a pseudo-terminal: any Protocol 1.0 client (this driver, the
// vendor's SDK, the `dxl` tool) opens slave_path() and talks to it as to a USB2Dynamixel.
//
//   EmulatorOptions options;  // IDs 1-7
//   StatusOr<std::unique_ptr<Emulator>> bus = Emulator::Start(options);
//   serial::Port::Open((*bus)->slave_path(), 1'000'000) ...
//   (*bus)->DropReplies(3, 1);  // fault injection for tests
//
// Each servo has the full control table (ax18a.h) with factory defaults, read-only fields, range
// checks (range error bit), angle limits (angle limit bit), the EEPROM lock, status return level
// and return delay. Behind the table sits a Plant: the default is a first-order servo; the MuJoCo
// twin plugs in its own.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "common/status.h"

namespace armplan::dynamixel {

//! What the control table asks of the motor.
struct PlantCommand {
  int goal_position_ticks = 512;
  int moving_speed = 0;      //!< 0.111 rpm per unit; 0 = as fast as possible.
  int torque_limit = 1023;   //!< 0.1 % of stall torque per unit.
  bool torque_enabled = false;
  int cw_compliance_margin = 1;    //!< Dead band below the goal [ticks] (factory 1).
  int ccw_compliance_margin = 1;   //!< Dead band above the goal [ticks].
  int cw_compliance_slope = 32;    //!< Error over which torque ramps to the limit [ticks].
  int ccw_compliance_slope = 32;
};

//! What the motor reports back into the control table.
struct PlantState {
  double position_ticks = 512;
  double speed_ticks_per_s = 0;   //!< + = CCW (ticks increasing).
  double load_fraction = 0;       //!< Motor torque / stall torque, + = CCW, in [-1, 1].
  double temperature_c = 35;
  double voltage_v = 12;
};

//! The physics behind one servo. Called from the emulator's thread with its lock held.
class Plant {
 public:
  virtual ~Plant() = default;
  //! Advances by dt_s under command; returns the new state.
  virtual PlantState Step(const PlantCommand& command, double dt_s) = 0;
  virtual PlantState State() const = 0;
  //! Told after every packet that may have changed the command, so a plant that runs on its own
  //! clock (the MuJoCo twin) sees a new goal at once rather than at the next packet.
  virtual void OnCommand(const PlantCommand& /*command*/) {}
};

//! Moves toward the goal with time constant tau, no faster than the moving speed (or the
//! AX-18A's 97 rpm no-load speed), and stalls when an external torque opposing the motion
//! reaches the torque limit. Load reports the torque the motor exerts against the external one.
class FirstOrderPlant : public Plant {
 public:
  explicit FirstOrderPlant(double initial_position_ticks = 512, double time_constant_s = 0.02)
      : time_constant_s_(time_constant_s) {
    state_.position_ticks = initial_position_ticks;
  }
  //! External torque as a function of position, as a fraction of stall torque (+ = CCW).
  void SetExternalTorque(std::function<double(double position_ticks)> torque_fraction) {
    external_ = std::move(torque_fraction);
  }
  void SetTemperature(double temperature_c) { state_.temperature_c = temperature_c; }
  PlantState Step(const PlantCommand& command, double dt_s) override;
  PlantState State() const override { return state_; }

 private:
  double time_constant_s_;
  PlantState state_;
  std::function<double(double)> external_;
};

struct EmulatorOptions {
  std::vector<int> ids = {1, 2, 3, 4, 5, 6, 7};
  //! Deliver bytes no faster than the wire would at baud_bps (10 bits a byte), so bus
  //! benchmarks measure a real bus's timing rather than a pty's.
  bool baud_timing = false;
  int baud_bps = 1'000'000;
  //! Initial return delay register (2 us units); the AX-18A factory value is 250 = 500 us.
  int return_delay_code = 250;
};

class Emulator {
 public:
  //! Creates the pty and starts serving on a thread.
  static StatusOr<std::unique_ptr<Emulator>> Start(const EmulatorOptions& options);
  ~Emulator();  //!< Stops the thread, closes the pty, removes a link made by Link().
  Emulator(const Emulator&) = delete;
  Emulator& operator=(const Emulator&) = delete;

  //! The pty device a client opens, e.g. /dev/pts/5.
  const std::string& slave_path() const { return slave_path_; }
  //! Makes link_path a symlink to slave_path() (replacing an old symlink there).
  Status Link(const std::string& link_path);

  // Fault injection, keyed by the servo's current ID. Each fails with NOT_FOUND for an
  // unknown ID.
  Status DropReplies(int id, int count);                    //!< The next count replies vanish.
  Status DelayReplies(int id, int count, double delay_s);   //!< The next count come late.
  Status CorruptReplyChecksums(int id, int count);          //!< The next count have a bad CHK.
  Status SetAlarm(int id, uint8_t condition_bits);          //!< Overload/overheat/voltage bits.
  Status SetConnected(int id, bool connected);              //!< A disconnected servo is silent.
  //! Replaces a servo's plant (the twin's hook).
  Status SetPlant(int id, std::unique_ptr<Plant> plant);
  //! Runs fn on a servo's plant with the emulator's lock held.
  Status WithPlant(int id, const std::function<void(Plant&)>& fn);

  //! A copy of a servo's 50-byte control table.
  StatusOr<std::vector<uint8_t>> ControlTable(int id);
  //! Instruction packets received, by instruction code (broadcast ones included).
  std::map<uint8_t, int> InstructionCounts();
  //! Instruction packets received with a bad checksum.
  int BadChecksumCount();

 private:
  struct Servo;
  Emulator() = default;
  void Serve();
  Servo* FindLocked(int id);
  void HandlePacketLocked(int id, uint8_t instruction, const std::vector<uint8_t>& params,
                          bool bad_checksum, std::vector<std::vector<uint8_t>>& replies,
                          std::vector<double>& reply_delays_s);
  void StepPlantsLocked(double now_s);

  EmulatorOptions options_;
  int master_fd_ = -1;
  int slave_fd_ = -1;   //!< Held open so the master never sees a hang-up between clients.
  int wake_pipe_[2] = {-1, -1};
  std::string slave_path_;
  std::string link_path_;
  std::thread thread_;
  std::atomic<bool> running_{false};
  std::mutex mutex_;
  std::vector<std::unique_ptr<Servo>> servos_;
  std::map<uint8_t, int> instruction_counts_;
  int bad_checksums_ = 0;
  double last_step_s_ = 0;
};

}  // namespace armplan::dynamixel
