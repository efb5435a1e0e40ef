// The standard channels' producer: observe (copy) on the caller's thread, encode on ours.
#include "server/view/arm_publisher.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>

namespace armplan::view {

ArmPublisher::ArmPublisher(std::shared_ptr<Hub> hub, const ArmChannels& channels,
                           const ArmModel& model, ArmPublisherOptions options)
    : hub_(std::move(hub)),
      channels_(channels),
      model_(model),
      kinematics_(model_),
      options_(options) {}

ArmPublisher::~ArmPublisher() { Stop(); }

void ArmPublisher::SetTruthSource(std::shared_ptr<rpc::SimControl> sim,
                                  std::vector<SimObjectShape> shapes) {
  sim_ = std::move(sim);
  shapes_ = std::move(shapes);
}

void ArmPublisher::Start() {
  if (encoder_.joinable()) return;
  // Each thread lowers its own priority (Linux: niceness is per thread).
  auto yield_to_control = [nice = options_.thread_nice] {
    (void)setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), nice);
  };
  encoder_ = std::thread([this, yield_to_control] {
    yield_to_control();
    EncodeLoop();
  });
  poller_ = std::thread([this, yield_to_control] {
    yield_to_control();
    PollLoop();
  });
}

void ArmPublisher::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    quit_ = true;
  }
  cv_.notify_all();
  { std::lock_guard<std::mutex> lock(poll_mutex_); }
  poll_cv_.notify_all();
  if (poller_.joinable()) poller_.join();
  if (encoder_.joinable()) encoder_.join();
}

grab::GrabObserver ArmPublisher::Observer() {
  std::shared_ptr<ArmPublisher> self = shared_from_this();
  return {
      .feedback = [self](const dynamixel::ArmFeedback& fb) { self->ObserveFeedback(fb); },
      .scan = [self](const perception::LaserScan& scan) { self->ObserveScan(scan); },
      .detection = [self](const perception::Detection& d) { self->ObserveDetection(d); },
      .trajectory = [self](const motion::JointTrajectory& t,
                           double gripper_rad) { self->ObserveTrajectory(t, gripper_rad); },
      .event = [self](const grab::GrabEvent& e) { self->ObserveGrabEvent(e); },
  };
}

bool ArmPublisher::FeedbackWanted() const {
  return hub_->Wanted(channels_.tf) || hub_->Wanted(channels_.joint_states);
}
bool ArmPublisher::ScanWanted() const {
  return hub_->Wanted(channels_.scan) || hub_->Wanted(channels_.targets);
}

void ArmPublisher::ObserveFeedback(const dynamixel::ArmFeedback& feedback) {
  feedback_seq_.fetch_add(1, std::memory_order_relaxed);
  if (!FeedbackWanted()) return;
  Push({.time_ns = NowNs(), .work = feedback});
}
void ArmPublisher::ObserveScan(const perception::LaserScan& scan) {
  if (!hub_->Wanted(channels_.scan)) return;
  Push({.time_ns = NowNs(), .work = scan});
}
void ArmPublisher::ObserveDetection(const perception::Detection& detection) {
  if (!hub_->Wanted(channels_.targets)) return;
  Push({.time_ns = NowNs(), .work = detection});
}
void ArmPublisher::ObserveTrajectory(const motion::JointTrajectory& trajectory,
                                     double gripper_rad) {
  if (!hub_->Wanted(channels_.plan)) return;
  Push({.time_ns = NowNs(), .work = TrajectoryWork{trajectory, gripper_rad}});
}
void ArmPublisher::ObserveGrabEvent(const grab::GrabEvent& event) {
  if (!hub_->Wanted(channels_.grab)) return;
  Push({.time_ns = NowNs(), .work = event});
}

void ArmPublisher::PublishRobotDescription(const std::string& urdf) {
  if (channels_.robot_description == 0) return;
  hub_->Publish(channels_.robot_description, NowNs(), RobotDescriptionJson(urdf));
}

void ArmPublisher::Push(Pending item) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (quit_) return;
    pending_.push_back(std::move(item));
    while (pending_.size() > options_.max_pending) {
      pending_.pop_front();
      ++dropped_;
    }
  }
  cv_.notify_one();
}

std::uint64_t ArmPublisher::dropped() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return dropped_;
}

void ArmPublisher::EncodeLoop() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    cv_.wait(lock, [&] { return quit_ || !pending_.empty(); });
    if (quit_) return;
    // The servos' reads first, oldest first: a plan or a scan queued ahead of them must not make
    // the joints a viewer sees lag the arm (a plan's path is the costliest item to encode).
    auto next = std::find_if(pending_.begin(), pending_.end(), [](const Pending& p) {
      return std::holds_alternative<dynamixel::ArmFeedback>(p.work);
    });
    if (next == pending_.end()) next = pending_.begin();
    Pending item = std::move(*next);
    pending_.erase(next);
    lock.unlock();
    Encode(item);
    lock.lock();
  }
}

void ArmPublisher::Encode(Pending& item) {
  const std::uint64_t t = item.time_ns;
  if (auto* fb = std::get_if<dynamixel::ArmFeedback>(&item.work)) {
    if (hub_->Wanted(channels_.tf)) {
      hub_->Publish(channels_.tf, t,
                    FrameTransformsJson(ArmFrames(kinematics_, fb->joints_rad), t));
    }
    if (hub_->Wanted(channels_.joint_states)) {
      hub_->Publish(channels_.joint_states, t,
                    JointStateJson(model_, *fb, t, feedback_seq_.load(std::memory_order_relaxed)));
    }
  } else if (auto* scan = std::get_if<perception::LaserScan>(&item.work)) {
    hub_->Publish(channels_.scan, t, LaserScanJson(*scan, t));
  } else if (auto* d = std::get_if<perception::Detection>(&item.work)) {
    hub_->Publish(channels_.targets, t, TargetsJson(model_, *d, t));
  } else if (auto* traj = std::get_if<TrajectoryWork>(&item.work)) {
    hub_->Publish(channels_.plan, t,
                  PlanJson(GripperPath(kinematics_, traj->trajectory, traj->gripper_rad),
                           traj->trajectory.duration_s, t));
  } else if (auto* e = std::get_if<grab::GrabEvent>(&item.work)) {
    hub_->Publish(channels_.grab, t, GrabLogJson(*e, t));
  } else if (auto* truth = std::get_if<rpc::SimTruth>(&item.work)) {
    hub_->Publish(channels_.truth, t, TruthJson(*truth, shapes_, t));
  }
}

void ArmPublisher::PollLoop() {
  using Clock = std::chrono::steady_clock;
  auto period = [](double s) {
    return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
  };
  Clock::time_point next_feedback = Clock::now(), next_scan = next_feedback,
                    next_truth = next_feedback;
  std::unique_lock<std::mutex> lock(poll_mutex_);
  for (;;) {
    const Clock::time_point wake = std::min({next_feedback, next_scan, next_truth});
    poll_cv_.wait_until(lock, wake, [&] {
      std::lock_guard<std::mutex> quit_lock(mutex_);
      return quit_;
    });
    {
      std::lock_guard<std::mutex> quit_lock(mutex_);
      if (quit_) return;
    }
    const Clock::time_point now = Clock::now();
    lock.unlock();
    // Each poll reads a device and returns through the Observe calls; its own time counts
    // from when it ends, so a slow device is polled less often, never back to back.
    if (now >= next_feedback) {
      if (pollers_.feedback && FeedbackWanted()) pollers_.feedback();
      next_feedback = Clock::now() + period(options_.feedback_poll_period_s);
    }
    if (now >= next_scan) {
      if (pollers_.scan && ScanWanted()) pollers_.scan();
      next_scan = Clock::now() + period(options_.scan_poll_period_s);
    }
    if (now >= next_truth) {
      if (sim_ && channels_.truth != 0 && hub_->Wanted(channels_.truth)) {
        Push({.time_ns = NowNs(), .work = sim_->Truth(/*events_after=*/UINT64_MAX)});
      }
      next_truth = Clock::now() + period(options_.truth_period_s);
    }
    lock.lock();
  }
}

}  // namespace armplan::view
