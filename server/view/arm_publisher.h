// The producer of the standard channels: takes what the service reads and does (feedback,
// scans, detections, trajectories, grab events, the twin's truth) and publishes it into the hub
// as JSON, from a thread of its own so that the control loop only copies a feedback read.
//
//   auto pub = std::make_shared<ArmPublisher>(hub, channels, model);
//   controller.SetObserver(pub->Observer());               // the grab's reads, plans, events
//   pub->SetPollers({.feedback = [&] { ReadServos(); }, .scan = [&] { ScanAndDetect(); }});
//   pub->SetTruthSource(sim, shapes);                       // sim mode
//   pub->Start();
//
// Nothing is copied or built for a channel nobody takes (Hub::Wanted), except the latched
// /plan and /robot_description.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include "planner/kinematics/arm_kinematics.h"
#include "planner/model/arm_model.h"
#include "server/grab/grab_controller.h"
#include "server/sim_control.h"
#include "server/view/channels.h"
#include "server/view/hub.h"
#include "server/view/messages.h"

namespace armplan::view {

struct ArmPublisherOptions {
  //! Idle polls (no motion running; someone takes the channel): the servos for /tf and
  //! /joint_states, the LIDAR for /scan and /targets, the twin for /truth [s]. A motion
  //! publishes every control cycle's read itself; 20 Hz is smooth enough to watch an idle arm
  //! and costs the bus one read in 25 cycles.
  double feedback_poll_period_s = 0.05;
  double scan_poll_period_s = 0.2;  //!< 5 Hz: a scan holds the LIDAR for 25 ms.
  double truth_period_s = 0.1;
  //! Work waiting for the encoder thread: past this, the oldest is dropped and counted (the
  //! encoder is far faster than the 50 Hz feedback; this only bounds a stall).
  std::size_t max_pending = 256;
  //! Niceness of the encoder and poller threads. 0: at 10, on 2 cores busy with the twin and a
  //! browser, the encoder starved and the joints a viewer saw fell 100-300 ms behind the arm
  //! (test_view_page); the control loop's cost of the stream is measured by view_bench.
  int thread_nice = 0;
};

//! The idle polls: each is called on the poller thread when due and wanted; each reads its
//! device and hands the result back through the Observe* calls (or Observer()). Empty: none.
struct ArmPollers {
  std::function<void()> feedback{};
  std::function<void()> scan{};
};

//! Owned by a std::shared_ptr (Observer() shares it with the controller).
class ArmPublisher : public std::enable_shared_from_this<ArmPublisher> {
 public:
  ArmPublisher(std::shared_ptr<Hub> hub, const ArmChannels& channels, const ArmModel& model,
               ArmPublisherOptions options = {});
  ~ArmPublisher();  // Stop()
  ArmPublisher(const ArmPublisher&) = delete;
  ArmPublisher& operator=(const ArmPublisher&) = delete;

  //! Before Start.
  void SetPollers(ArmPollers pollers) { pollers_ = std::move(pollers); }
  //! Sim mode, before Start: /truth from the twin, objects drawn with these shapes.
  void SetTruthSource(std::shared_ptr<rpc::SimControl> sim, std::vector<SimObjectShape> shapes);
  //! Starts the encoder and poller threads.
  void Start();
  void Stop();

  //! The hooks for a GrabController (all five filled); they keep this publisher alive, and do
  //! nothing once it is stopped.
  grab::GrabObserver Observer();

  // Sources, safe from any thread; each returns at once (a copy into the pending queue).
  void ObserveFeedback(const dynamixel::ArmFeedback& feedback);
  void ObserveScan(const perception::LaserScan& scan);
  void ObserveDetection(const perception::Detection& detection);
  void ObserveTrajectory(const motion::JointTrajectory& trajectory, double gripper_rad);
  void ObserveGrabEvent(const grab::GrabEvent& event);
  //! The URDF for /robot_description (latched: later subscribers get it too).
  void PublishRobotDescription(const std::string& urdf);

  //! Work items dropped because the encoder fell behind (see max_pending).
  std::uint64_t dropped() const;
  //! Someone takes /tf or /joint_states (the feedback poller's condition).
  bool FeedbackWanted() const;
  //! Someone takes /scan or /targets.
  bool ScanWanted() const;

 private:
  struct TrajectoryWork {
    motion::JointTrajectory trajectory{};
    double gripper_rad = 0;
  };
  // One unit of work for the encoder, stamped when it was observed.
  struct Pending {
    std::uint64_t time_ns = 0;
    std::variant<dynamixel::ArmFeedback, perception::LaserScan, perception::Detection,
                 TrajectoryWork, grab::GrabEvent, rpc::SimTruth>
        work{};
  };
  void Push(Pending item);
  void EncodeLoop();
  void PollLoop();
  void Encode(Pending& item);

  std::shared_ptr<Hub> hub_;
  const ArmChannels channels_;
  const ArmModel model_;
  const kinematics::ArmKinematics kinematics_;
  const ArmPublisherOptions options_;
  ArmPollers pollers_;
  std::shared_ptr<rpc::SimControl> sim_;
  std::vector<SimObjectShape> shapes_;
  std::atomic<std::uint64_t> feedback_seq_{0};

  mutable std::mutex mutex_;  // guards the next five
  std::condition_variable cv_;
  std::deque<Pending> pending_;
  bool quit_ = false;
  std::uint64_t dropped_ = 0;
  std::thread encoder_, poller_;
  std::mutex poll_mutex_;  // the poller's sleep
  std::condition_variable poll_cv_;
};

}  // namespace armplan::view
