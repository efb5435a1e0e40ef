// Driver for a Hokuyo URG-series sensor (UTM-30LX) over SCIP 2.0: handshake (VV/PP/II, taking
// DMIN, DMAX, ARES, AMIN, AMAX, AFRT and SCAN from the sensor), laser on/off, one scan with GD,
// continuous scans with MD, host timestamps, and reconnection when the device comes back.
//
//   UrgDriver lidar({.port_path = "/dev/ttyACM0"});
//   if (Status s = lidar.Connect(); !s.ok()) ...
//   StatusOr<perception::LaserScan> scan = lidar.GrabScan();        // GD
//   lidar.StartStreaming();  while (...) { auto s = lidar.ReadStreamedScan(); }   // MD
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "common/status.h"
#include "drivers/hokuyo/scip.h"
#include "drivers/serial/port.h"
#include "planner/perception/laser_scan.h"

namespace armplan::hokuyo {

//! What the sensor said about itself in VV, PP and II.
struct SensorInfo {
  std::map<std::string, std::string> version;     //!< VV: VEND, PROD, FIRM, PROT, SERI.
  std::map<std::string, std::string> parameters;  //!< PP: MODL, DMIN, ... as sent.
  std::map<std::string, std::string> state;       //!< II: MODL, LASR, SCSP, MESM, ...
  int dmin_mm = 0, dmax_mm = 0, ares = 0, amin = 0, amax = 0, afrt = 0, scan_rpm = 0;
  double ScanPeriodS() const { return 60.0 / scan_rpm; }
  double StepRad() const;
};

struct DriverOptions {
  std::string port_path;                          //!< e.g. /dev/ttyACM0 or a pty link.
  std::chrono::milliseconds reply_timeout{1000};  //!< Per command reply.
  int first_step = -1;                            //!< -1: the sensor's AMIN.
  int last_step = -1;                             //!< -1: the sensor's AMAX.
  int cluster = 1;                                //!< Steps per reported ray (1-99).
  int skip_scans = 0;                             //!< MD: scans skipped between two sent (0-9).
  //! Reconnect attempts on UNAVAILABLE within one call, each after reconnect_delay.
  int reconnect_attempts = 3;
  std::chrono::milliseconds reconnect_delay{100};
  //! A command whose reply arrives garbled (a failed checksum) is sent again, this many times.
  int garbled_reply_retries = 2;
  //! After a garbled reply, how long a good copy may still come before the command is re-sent.
  std::chrono::milliseconds garbled_reply_grace{100};
};

class UrgDriver {
 public:
  explicit UrgDriver(DriverOptions options);

  //! Opens the port, stops any stream (QT), drops stale input and runs VV, PP, II.
  Status Connect();
  void Disconnect();
  bool connected() const { return port_ != nullptr && handshake_done_; }
  const SensorInfo& info() const { return info_; }

  Status LaserOn();   //!< BM; "already on" counts as success.
  Status LaserOff();  //!< QT (also stops streaming).
  Status Reset();     //!< RS.

  //! One scan with GD (switches the laser on first). Reconnects when the device came back.
  StatusOr<perception::LaserScan> GrabScan();
  //! MD: num_scans = 0 streams until StopStreaming.
  Status StartStreaming(int num_scans = 0);
  //! Waits for the next streamed scan. After the device went away and came back, the driver
  //! reconnects and restarts the stream (unlimited streams only).
  StatusOr<perception::LaserScan> ReadStreamedScan();
  Status StopStreaming();
  bool streaming() const { return streaming_; }

  //! Sends a raw command and returns the parsed reply whose echo matches it (for tools, tests).
  StatusOr<ScipReply> Transact(const std::string& command_line);

  //! Number of successful reconnections since construction.
  int reconnects() const { return reconnects_; }
  //! Number of commands sent again because their reply came garbled.
  int garbled_replies() const { return garbled_replies_; }

 private:
  //! *garbled (if given) is set when a reply to the echo came but failed its checksum; the wait
  //! then ends garbled_reply_grace after it, unless a good copy comes.
  StatusOr<ScipReply> ReadReply(std::string_view expected_echo_prefix,
                                std::chrono::milliseconds timeout, bool* garbled = nullptr);
  StatusOr<perception::LaserScan> ToLaserScan(const MeasurementData& m, bool streamed) const;
  //! Host steady-clock time of a scan start from its sensor timestamp and receive time [s].
  double HostStampS(std::uint32_t sensor_ms, double received_s);
  Status Reconnect();
  int first_step() const { return options_.first_step < 0 ? info_.amin : options_.first_step; }
  int last_step() const { return options_.last_step < 0 ? info_.amax : options_.last_step; }
  ScanRequest MeasureRequest(ScanRequest::Kind kind, int num_scans) const;

  DriverOptions options_;
  std::unique_ptr<serial::Port> port_;  //!< Null while disconnected.
  ReplyAssembler rx_;
  SensorInfo info_;
  bool handshake_done_ = false;
  bool streaming_ = false;
  int stream_num_scans_ = 0;
  int reconnects_ = 0;
  int garbled_replies_ = 0;
  std::string stream_echo_prefix_;
  // Sensor clock -> host clock: the smallest (receive time - sensor time) seen, since transport
  // delay only ever adds (the usual URG approach).
  std::optional<double> clock_offset_s_;
  std::uint32_t last_sensor_ms_ = 0;
  std::uint64_t sensor_wraps_ = 0;
};

}  // namespace armplan::hokuyo
