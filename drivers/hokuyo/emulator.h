// A virtual Hokuyo UTM-30LX on a pseudo-terminal, speaking SCIP 2.0 (VV, PP, II, BM, QT, RS,
// GD/GS, MD/MS with interval and count, error statuses for bad parameters) at the sensor's own
// scan rate (SCAN rpm: 2400 = 25 ms per scan). Ranges come from a RangeSource: by default an
// analytic scene with a noise model, loaded from a YAML scene file (docs/LIDAR.md).
//
//   auto scene = LoadSceneFile("config/scenes/default.yaml");
//   auto emu = Emulator::Start({.link_path = "/tmp/lidar"},
//                              std::make_unique<AnalyticSceneSource>(*scene));
//   // any SCIP 2.0 client can now open /tmp/lidar
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "common/status.h"
#include "planner/perception/planar_scene.h"

namespace armplan::hokuyo {

//! What the emulated sensor reports in VV/PP/II (defaults: the UTM-30LX of PROTOCOLS.md).
struct SensorParameters {
  std::string vendor = "Hokuyo Automatic Co.,Ltd.";
  std::string product = "SOKUIKI Sensor TOP-URG UTM-30LX";
  std::string firmware = "1.1.0 (armplan emulator)";
  std::string protocol = "SCIP 2.0";
  std::string serial = "EMU00001";
  std::string model = "UTM-30LX";
  int dmin_mm = 23;     //!< Shortest valid reading; smaller values are error codes [mm].
  int dmax_mm = 60000;  //!< Longest reading [mm].
  int ares = 1440;      //!< Steps per revolution.
  int amin = 0;         //!< First measurable step.
  int amax = 1080;      //!< Last measurable step.
  int afrt = 540;       //!< Step pointing along +x.
  int scan_rpm = 2400;  //!< Motor speed [rpm]; one scan per revolution.
  double ScanPeriodS() const { return 60.0 / scan_rpm; }
};

//! Range noise of the analytic source: reading = true range + bias + N(0, sigma^2).
struct NoiseModel {
  double sigma_m = 0.01;      //!< [m]; the UTM-30LX's +-30 mm is roughly 3 sigma.
  double bias_m = 0;          //!< [m].
  std::uint64_t seed = 1;     //!< Fixed seed: the same scene gives the same scans.
  double max_range_m = 30.0;  //!< Surfaces beyond this give error code 1 (no object) [m].
};

//! Where readings come from. Called from the emulator's thread once per scan.
class RangeSource {
 public:
  virtual ~RangeSource() = default;
  //! Fills readings[k] for step amin + k, k in [0, amax - amin]: a distance in mm >= dmin_mm, or
  //! an error code below dmin_mm (1 no object, 2 too near, 3 measurement error, ...).
  virtual void Measure(double scan_start_s, const SensorParameters& sensor,
                       std::vector<std::uint32_t>* readings) = 0;
};

//! Ray casts against a PlanarScene (in the LIDAR frame) plus the noise model.
class AnalyticSceneSource : public RangeSource {
 public:
  AnalyticSceneSource(perception::PlanarScene scene, NoiseModel noise);
  void Measure(double scan_start_s, const SensorParameters& sensor,
               std::vector<std::uint32_t>* readings) override;

 private:
  perception::PlanarScene scene_;
  NoiseModel noise_;
  std::mt19937_64 rng_;
};

//! What the MuJoCo twin needs beyond the planar outline of a scene object (docs/TWIN.md).
//! The analytic LIDAR source ignores it; every key is optional in the file.
struct ObjectPhysics {
  double height_m = 0;    //!< Standing on the ground, [m].
  double mass_kg = 0;     //!< [kg]; unused for a static object.
  double friction = 0.8;  //!< Sliding friction coefficient (MuJoCo's first friction value).
  bool is_static = false; //!< true: fixed to the world; false: a free body that can tip and slide.
  //! Cylinders in the twin: carried across the ground at this horizontal velocity (scene frame)
  //! until the arm first touches it, as on a slow conveyor [m/s] (docs/TWIN.md).
  double velocity_x_m_per_s = 0, velocity_y_m_per_s = 0;
};
//! Defaults when a file leaves the physical keys out: tall light tubes that can fall over, and
//! boxes that are fixed obstacles (old scene files keep loading and mean what they meant).
inline constexpr ObjectPhysics kDefaultCylinderPhysics{0.45, 0.15, 0.8, false, 0, 0};
inline constexpr ObjectPhysics kDefaultBoxPhysics{0.5, 2.0, 0.8, true, 0, 0};
inline constexpr double kDefaultWallHeightM = 1.0;

struct SceneFile {
  perception::PlanarScene scene;
  NoiseModel noise;
  std::vector<ObjectPhysics> cylinder_physics;  //!< One per scene.cylinders entry.
  std::vector<ObjectPhysics> box_physics;       //!< One per scene.boxes entry.
  double wall_height_m = kDefaultWallHeightM;   //!< Walls are static, [m].
};
//! Loads a scene YAML (cylinders, boxes, walls, noise; docs/LIDAR.md). Unknown keys, missing
//! keys and bad values are INVALID_ARGUMENT with the file and key in the message.
StatusOr<SceneFile> LoadSceneFile(const std::string& path);
StatusOr<SceneFile> ParseSceneYaml(const std::string& yaml_text, const std::string& source_name);

struct EmulatorOptions {
  std::string link_path;  //!< Symlink made to the pty's slave; empty for none.
  SensorParameters sensor;
};

class Emulator {
 public:
  //! Opens a pty, links it and starts serving on a thread.
  static StatusOr<std::unique_ptr<Emulator>> Start(EmulatorOptions options,
                                                   std::unique_ptr<RangeSource> source);
  ~Emulator();
  Emulator(const Emulator&) = delete;
  Emulator& operator=(const Emulator&) = delete;

  //! Stops serving, closes the pty (clients see the device vanish) and removes the link.
  void Stop();
  //! The pty slave, e.g. /dev/pts/7.
  const std::string& device_path() const { return slave_path_; }
  //! Number of scan data replies sent (GD/GS and MD/MS).
  std::uint64_t scans_sent() const { return scans_sent_.load(); }

  // Fault injection (thread-safe; the serving thread acts on it at its next pass).
  //! A disconnected sensor is silent: commands are read and dropped, no scan is sent. Connected
  //! again, it is as after a power cycle: laser off, no stream, nothing pending.
  void SetConnected(bool connected);
  //! The next `count` replies arrive garbled: noise glued to the front of the echo and the last
  //! line's last character changed, so that line's checksum fails. 0 cancels what is left.
  void GarbleReplies(int count) { garble_replies_.store(count); }

 private:
  Emulator(EmulatorOptions options, std::unique_ptr<RangeSource> source);
  void Serve();
  void HandleLine(const std::string& line, double now_s);
  void SendMeasurement(const std::string& echo, char kind, int start, int end, int cluster,
                       double scan_start_s);
  void Send(const std::string& bytes);
  void MeasureScan(double scan_start_s);

  struct Stream {
    bool active = false;
    char kind = 'D';  // 'D' 3-char, 'S' 2-char
    int start = 0, end = 0, cluster = 1, skip = 0;
    int remaining = 0;  // 0 with unlimited = true streams until QT
    bool unlimited = false;
    std::string command;  // echo without the count digits: "MD0000108001" + skip digit
    std::string tag;
    long next_scan = 0;  // index of the next scan to send
  };
  struct PendingSingle {
    std::string echo;
    char kind = 'D';
    int start = 0, end = 0, cluster = 1;
    long scan = 0;  // reply once this scan has been measured
  };

  EmulatorOptions options_;
  std::unique_ptr<RangeSource> source_;
  int master_fd_ = -1, slave_fd_ = -1;
  std::string slave_path_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> scans_sent_{0};
  std::atomic<bool> connected_{true};
  std::atomic<bool> power_cycled_{false};  // set on reconnect, cleared by the serving thread
  std::atomic<int> garble_replies_{0};
  std::mutex stop_mutex_;
  bool stopped_ = false;

  // Serving state (emulator thread only).
  bool laser_on_ = false;
  Stream stream_;
  std::vector<PendingSingle> pending_;
  std::vector<std::uint32_t> readings_;
  long measured_scan_ = -1;
  double t0_s_ = 0;
  std::string rx_line_;
};

}  // namespace armplan::hokuyo
