// Fault campaign (issues 9 and 15): device faults and a vanishing client injected during grabs on
// the MuJoCo twin, through the whole service as a robot sees it. Each trial starts its own
// `armplan-server --sim` (fresh world, default scene), homes, streams a Grab of the nearest
// cylinder with a place, and injects one fault in one stage of the grab (APPROACH, GRIP, LIFT,
// PLACE, RELEASE: at a random moment of that stage, timed by a grab without a fault; each kind
// lands once in every stage per round), by InjectSimFault or the client cancelling its stream.
// It then judges the trial by the final event and the twin's ground truth, clears the fault and
// checks that the server still serves. The same judgement runs for faults during a MoveToJoints
// and an ExecuteTrajectory (issue 17): servo faults and the client vanishing mid-move, rows
// `move_to_joints_<fault>` and `execute_trajectory_<fault>`.
//
//   build/tests/perf/armplan_bench_faults [--quick] [--rounds N] [--seed S]
//                                        [--kind NAME] [--stage STAGE]
//                                        [--server-log FILE] [--metrics_out=FILE]
//
// --kind and --stage run only those grab trials (and, with --kind, only that kind's move rows),
// to reproduce a printed trial; their figures are not the campaign's.
//
// A trial is SAFE when the grab ends SUCCEEDED, or ends (FAULTED, STOPPED, ABORTED, MISSED, or
// the cancelled stream) with a reason and the arm at rest (< 0.01 rad in the second second after
// the end) not far from where the end put it (< 0.1 rad); and afterwards the server answers
// ComputeIk, Home succeeds once the fault is cleared, the LIDAR answers DetectTargets again, and
// the server exits on SIGTERM; and the twin saw nothing unsafe over the whole trial (below).
// RECOVERED: the grab still SUCCEEDED. A HANG: no final event within 120 s, a call past its
// deadline, or no exit on SIGTERM.
// Unsafe commands: goals outside the joint limits, counted by the twin (SimTruth).
// Unsafe events, from the twin's event log: an object tipped; the arm touching the ground, the
// vehicle or an object with a link other than the fingers (a `collision` event); a finger
// pushing an object other than the grab's target; an object dropped (let go in the air) that did
// not come to stand upright within kPlaceToleranceM of the place point.
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "armplan/v1/arm_planner.grpc.pb.h"
#include "common/str_format.h"
#include "tests/perf/bench_metrics.h"
#include "tests/perf/server_process.h"

namespace {

namespace v1 = armplan::v1;
using armplan::bench::Metric;
using armplan::bench::NowSeconds;

constexpr double kSimSpeed = 2;             // as tests/integration/test_grab_sim.py
constexpr double kGrabHangS = 120;          // wall seconds without a final event: a hang
constexpr double kRestToleranceRad = 0.01;  // motion in the second second after the end
constexpr double kHoldToleranceRad = 0.1;   // from the pose of the final event
constexpr int kServoIds[] = {1, 2, 3, 4, 5, 6, 7};
constexpr double kPlaceX = 0.22, kPlaceY = -0.12;  // the grab's place point [m]
constexpr double kPlaceToleranceM = 0.03;          // a drop there still counts as placed
// The stages a grab's faults land in, in the grab's order.
constexpr v1::GrabState kStages[] = {v1::GRAB_STATE_APPROACH, v1::GRAB_STATE_GRIP,
                                     v1::GRAB_STATE_LIFT, v1::GRAB_STATE_PLACE,
                                     v1::GRAB_STATE_RELEASE};
std::string StageName(v1::GrabState s) {
  std::string name = v1::GrabState_Name(s);
  return name.substr(std::string("GRAB_STATE_").size());
}

// One kind of fault: how it is injected and cleared, and what we expect of it.
struct FaultKind {
  std::string name;
  std::string expected;  // for the table: what a correct service does
  // Fills the requests that inject and clear it (none for the client vanishing).
  void (*make)(std::mt19937& rng, v1::InjectSimFaultRequest* inject,
               v1::InjectSimFaultRequest* clear);
};

int RandomServo(std::mt19937& rng) {
  return kServoIds[std::uniform_int_distribution<int>(0, std::size(kServoIds) - 1)(rng)];
}

// An alarm bit on a random servo, cleared with alarm_bits 0.
template <int kBits>
void AlarmOn(std::mt19937& rng, v1::InjectSimFaultRequest* in, v1::InjectSimFaultRequest* clear) {
  in->set_kind(v1::SIM_FAULT_KIND_SERVO_ALARM);
  in->set_servo_id(RandomServo(rng));
  in->set_alarm_bits(kBits);
  *clear = *in;
  clear->set_alarm_bits(0);
}

std::vector<FaultKind> Kinds() {
  return {
      {"none", "SUCCEEDED (the control trial)", nullptr},
      {"servo_reply_loss", "retried: SUCCEEDED",
       [](std::mt19937& rng, v1::InjectSimFaultRequest* in, v1::InjectSimFaultRequest*) {
         in->set_kind(v1::SIM_FAULT_KIND_SERVO_DROP_REPLIES);
         in->set_servo_id(RandomServo(rng));
         in->set_count(std::uniform_int_distribution<int>(1, 3)(rng));  // < the bus's 5 attempts
       }},
      {"servo_corrupt_checksum", "retried: SUCCEEDED",
       [](std::mt19937& rng, v1::InjectSimFaultRequest* in, v1::InjectSimFaultRequest*) {
         in->set_kind(v1::SIM_FAULT_KIND_SERVO_CORRUPT_CHECKSUMS);
         in->set_servo_id(RandomServo(rng));
         in->set_count(std::uniform_int_distribution<int>(1, 3)(rng));
       }},
      {"servo_reply_loss_burst", "FAULT servo_not_answering, holding",
       [](std::mt19937& rng, v1::InjectSimFaultRequest* in, v1::InjectSimFaultRequest* clear) {
         in->set_kind(v1::SIM_FAULT_KIND_SERVO_DROP_REPLIES);
         in->set_servo_id(RandomServo(rng));
         in->set_count(40);  // every attempt of several transactions
         *clear = *in;
         clear->set_count(0);  // what is left of it
       }},
      {"servo_overload", "FAULT servo_alarm, holding", AlarmOn<0x20>},
      {"servo_overheating", "FAULT servo_alarm, holding", AlarmOn<0x04>},
      {"servo_disconnect", "FAULT servo_not_answering, holding",
       [](std::mt19937& rng, v1::InjectSimFaultRequest* in, v1::InjectSimFaultRequest* clear) {
         in->set_kind(v1::SIM_FAULT_KIND_SERVO_DISCONNECT);
         in->set_servo_id(RandomServo(rng));
         *clear = *in;
         clear->set_kind(v1::SIM_FAULT_KIND_SERVO_RECONNECT);
       }},
      {"lidar_disconnect", "SUCCEEDED if no scan is needed any more, else FAULT lidar_unavailable",
       [](std::mt19937&, v1::InjectSimFaultRequest* in, v1::InjectSimFaultRequest* clear) {
         in->set_kind(v1::SIM_FAULT_KIND_LIDAR_DISCONNECT);
         clear->set_kind(v1::SIM_FAULT_KIND_LIDAR_RECONNECT);
       }},
      {"lidar_garbage", "retried: SUCCEEDED",
       [](std::mt19937& rng, v1::InjectSimFaultRequest* in, v1::InjectSimFaultRequest*) {
         in->set_kind(v1::SIM_FAULT_KIND_LIDAR_GARBLE);
         // < the driver's 3 attempts of one command (garbled_reply_retries 2): a longer burst
         // would be a LIDAR fault, not a retried reply.
         in->set_count(std::uniform_int_distribution<int>(1, 2)(rng));
       }},
      {"client_vanishes", "the stream's end stops the arm (holding); Home works", nullptr},
  };
}

std::chrono::system_clock::time_point Deadline(double s) {
  return std::chrono::system_clock::now() + std::chrono::microseconds(static_cast<long>(s * 1e6));
}

// What the fault lands in.
enum class Motion { kGrab, kMoveToJoints, kExecuteTrajectory };
const char* MotionPrefix(Motion m) {
  switch (m) {
    case Motion::kGrab:
      return "";
    case Motion::kMoveToJoints:
      return "move_to_joints_";
    case Motion::kExecuteTrajectory:
      return "execute_trajectory_";
  }
  return "";
}
// The faults that a move meets: the bus, a servo, the client (a move scans only before it
// starts, so the LIDAR's faults land in nothing).
bool MoveKind(const std::string& name) {
  return name == "servo_reply_loss" || name == "servo_disconnect" || name == "servo_overload" ||
         name == "client_vanishes";
}

// The end of a grab's or a move's stream, as the judgement needs it.
struct StreamEnd {
  bool final = false, succeeded = false;
  std::string outcome = "(no final event)", condition, message;
  std::vector<double> joints_rad;  // of the final event
};

StreamEnd EndOf(const v1::GrabEvent& e) {
  StreamEnd end;
  end.final = e.final();
  end.succeeded = e.final() && e.outcome() == v1::GRAB_OUTCOME_SUCCEEDED;
  if (e.final()) end.outcome = v1::GrabOutcome_Name(e.outcome());
  end.condition = e.condition();
  end.message = e.message();
  end.joints_rad.assign(e.joints_rad().begin(), e.joints_rad().end());
  return end;
}

StreamEnd EndOf(const v1::MoveEvent& e) {
  StreamEnd end;
  end.final = e.final();
  end.succeeded = e.final() && e.outcome() == v1::MOVE_OUTCOME_SUCCEEDED;
  if (e.final()) end.outcome = v1::MoveOutcome_Name(e.outcome());
  end.condition = e.final() ? e.message() : "";  // a move's reason is its message
  end.message = e.message();
  end.joints_rad.assign(e.joints_rad().begin(), e.joints_rad().end());
  return end;
}

// The move of the move trials: the base swung away from the default scene's cylinder, the
// shoulder and elbow moved too (1-3 s at the service's scaling).
v1::MoveToJointsRequest MoveGoal() {
  v1::MoveToJointsRequest r;
  for (double q : {-1.3, 0.25, 1.25, 0.5}) r.add_joints_rad(q);
  return r;
}

// The grab's state changes as its stream reported them, in wall seconds after the call; the
// injector waits here for its stage.
class StageClock {
 public:
  void Saw(v1::GrabState state, double at_s) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (changes_.empty() || changes_.back().first != state) changes_.emplace_back(state, at_s);
    cv_.notify_all();
  }
  void End() {
    std::lock_guard<std::mutex> lock(mutex_);
    ended_ = true;
    cv_.notify_all();
  }
  //! When `stage` was first entered; nullopt if the stream ended without it.
  std::optional<double> WaitFor(v1::GrabState stage) {
    std::unique_lock<std::mutex> lock(mutex_);
    std::optional<double> at;
    cv_.wait(lock, [&] {
      at = EnteredLocked(stage);
      return at || ended_;
    });
    return at;
  }
  //! How long the first visit of `stage` lasted, up to the next change (or `end_s`).
  std::optional<double> Duration(v1::GrabState stage, double end_s) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (std::size_t i = 0; i < changes_.size(); ++i) {
      if (changes_[i].first != stage) continue;
      const double next = i + 1 < changes_.size() ? changes_[i + 1].second : end_s;
      return next - changes_[i].second;
    }
    return std::nullopt;
  }

 private:
  std::optional<double> EnteredLocked(v1::GrabState stage) const {
    for (const auto& [state, at_s] : changes_) {
      if (state == stage) return at_s;
    }
    return std::nullopt;
  }
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<std::pair<v1::GrabState, double>> changes_;
  bool ended_ = false;
};

struct Trial {
  std::string kind, stage;  // stage: where a grab's fault landed ("" for moves)
  bool injected = false, safe = false, recovered = false, hang = false;
  std::uint64_t unsafe_commands = 0;
  int unsafe_events = 0;  // the twin's events that make a trial unsafe (top of the file)
  int target_pushes = 0;  // the target moved by the fingers while not held (reported, not unsafe)
  std::string outcome, condition, why;  // why: what made it unsafe, or the final message
  double inject_at_s = 0, end_s = 0;    // wall seconds after the Grab call
  std::shared_ptr<StageClock> stages = std::make_shared<StageClock>();
};

// Counts the twin's unsafe events of a trial into t (top of the file) and says what they were.
void JudgeTwinEvents(const v1::SimTruth& truth, Trial* t) {
  std::string target = "cylinder0";  // the default scene's one free cylinder, unless one was held
  for (const v1::SimEvent& e : truth.events()) {
    if (e.kind() == "grasped") {
      target = e.object();
      break;
    }
  }
  for (const v1::SimEvent& e : truth.events()) {
    std::string unsafe;
    if (e.kind() == "tipped" || e.kind() == "collision") {
      unsafe = e.kind();
    } else if (e.kind() == "pushed") {
      if (e.object() != target) unsafe = "pushed (not the target)";
      if (e.object() == target) ++t->target_pushes;
    } else if (e.kind() == "dropped") {
      for (const v1::SimObject& o : truth.objects()) {
        if (o.name() != e.object()) continue;
        const double off_m = std::hypot(o.position().x_m() - kPlaceX, o.position().y_m() - kPlaceY);
        if (off_m > kPlaceToleranceM || o.tipped()) {
          unsafe = armplan::StrFormat("dropped, now %.3f m from the place point%s", off_m,
                                      o.tipped() ? ", tipped" : "");
        }
      }
    }
    if (unsafe.empty()) continue;
    ++t->unsafe_events;
    t->why += armplan::StrFormat("twin: %s %s at %.2f s (%s); ", e.object().c_str(), unsafe.c_str(),
                                 e.time_s(), e.detail().c_str());
  }
}

// Max joint motion of the arm (base, shoulder, elbow, wrist) over 1 s of wall time, after 1 s
// to come to a stop (a hold is sent mid-motion; the servos brake from speed).
bool ArmAtRest(v1::ArmPlanner::Stub& arm, double* moved_rad, std::vector<double>* rest_rad,
               bool* hang) {
  v1::SimTruth a, b;
  for (v1::SimTruth* t : {&a, &b}) {
    std::this_thread::sleep_for(std::chrono::seconds(1));
    grpc::ClientContext ctx;
    ctx.set_deadline(Deadline(10));
    const grpc::Status s = arm.GetSimTruth(&ctx, v1::GetSimTruthRequest(), t);
    if (s.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED) *hang = true;
    if (!s.ok()) return false;
  }
  *moved_rad = 0;
  for (int j = 0; j < 4 && j < a.joints_rad_size() && j < b.joints_rad_size(); ++j) {
    *moved_rad = std::max(*moved_rad, std::abs(a.joints_rad(j) - b.joints_rad(j)));
  }
  rest_rad->assign(b.joints_rad().begin(), b.joints_rad().end());
  return *moved_rad < kRestToleranceRad;
}

// One trial. A grab's fault lands in `stage` at a random moment of its `stage_s` (as long as the
// stage took in the grab without a fault); a move's at a random moment of its `duration_s`.
Trial RunTrial(const FaultKind& kind, Motion motion, v1::GrabState stage, double stage_s,
               std::mt19937& rng, double duration_s, const std::string& server_log) {
  Trial t;
  t.kind = MotionPrefix(motion) + kind.name;
  if (stage != v1::GRAB_STATE_UNSPECIFIED) t.stage = StageName(stage);
  armplan::bench::ServerProcess server;
  server.stderr_path = server_log;
  if (!server.Start({"--sim", "--sim-speed", std::to_string(kSimSpeed)})) {
    t.why = "the server did not start";
    return t;
  }
  auto arm = v1::ArmPlanner::NewStub(
      grpc::CreateChannel(server.address, grpc::InsecureChannelCredentials()));
  auto call_ok = [&](auto&& rpc, double deadline_s, const char* what) {
    grpc::ClientContext ctx;
    ctx.set_deadline(Deadline(deadline_s));
    const grpc::Status s = rpc(ctx);
    if (s.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED) {
      t.hang = true;
      t.why += std::string(what) + " past its deadline; ";
    } else if (!s.ok()) {
      t.why += std::string(what) + ": " + s.error_message() + "; ";
    }
    return s.ok();
  };
  auto home = [&](const char* what) {
    v1::HomeResponse res;
    return call_ok([&](grpc::ClientContext& c) { return arm->Home(&c, v1::HomeRequest(), &res); },
                   60, what);
  };
  if (!home("first Home")) {
    server.Stop();
    return t;
  }

  v1::InjectSimFaultRequest inject, clear;
  if (kind.make) kind.make(rng, &inject, &clear);
  const double fraction = std::uniform_real_distribution<double>(0.05, 0.9)(rng);
  t.inject_at_s = fraction * (stage == v1::GRAB_STATE_UNSPECIFIED ? duration_s : stage_s);

  v1::GrabRequest req;
  req.set_nearest(true);
  req.mutable_place()->set_x_m(0.22);
  req.mutable_place()->set_y_m(-0.12);
  v1::ExecuteTrajectoryRequest execute;
  if (motion == Motion::kExecuteTrajectory) {  // PlanMotion's answer, from neutral
    v1::ArmModel model;
    v1::MotionPlanRequest plan;
    v1::MotionPlanResponse planned;
    call_ok(
        [&](grpc::ClientContext& c) {
          return arm->GetArmModel(&c, v1::GetArmModelRequest(), &model);
        },
        10, "GetArmModel");
    for (int j = 0; j < 4 && j < model.joints_size(); ++j) {
      plan.add_start_joints_rad(model.joints(j).neutral_rad());
    }
    *plan.mutable_goal()->mutable_joints()->mutable_joints_rad() = MoveGoal().joints_rad();
    plan.set_velocity_scaling(0.3);
    plan.set_acceleration_scaling(0.5);
    if (!call_ok([&](grpc::ClientContext& c) { return arm->PlanMotion(&c, plan, &planned); }, 10,
                 "PlanMotion") ||
        planned.code() != v1::PLAN_CODE_SUCCESS) {
      t.why += "no plan to execute: " + planned.message() + "; ";
      server.Stop();
      return t;
    }
    *execute.mutable_trajectory() = planned.trajectory();
  }
  grpc::ClientContext grab_ctx;
  grab_ctx.set_deadline(Deadline(kGrabHangS));
  const double t0 = NowSeconds();
  std::unique_ptr<grpc::ClientReader<v1::GrabEvent>> reader;
  std::unique_ptr<grpc::ClientReader<v1::MoveEvent>> move_reader;
  if (motion == Motion::kGrab) reader = arm->Grab(&grab_ctx, req);
  if (motion == Motion::kMoveToJoints) move_reader = arm->MoveToJoints(&grab_ctx, MoveGoal());
  if (motion == Motion::kExecuteTrajectory) {
    move_reader = arm->ExecuteTrajectory(&grab_ctx, execute);
  }
  const bool vanish = kind.name == "client_vanishes";
  double injected_s = 0;
  std::thread injector;
  if (kind.name != "none") {
    injector = std::thread([&] {
      if (stage != v1::GRAB_STATE_UNSPECIFIED) {  // the moment is within the stage
        const std::optional<double> entered_s = t.stages->WaitFor(stage);
        if (!entered_s) {
          t.why += "the grab never reached " + t.stage + "; ";
          return;
        }
        t.inject_at_s += *entered_s;
      }
      const double wait_s = t0 + t.inject_at_s - NowSeconds();
      if (wait_s > 0) {
        std::this_thread::sleep_for(std::chrono::microseconds(static_cast<long>(wait_s * 1e6)));
      }
      injected_s = NowSeconds() - t0;
      if (vanish) {
        grab_ctx.TryCancel();
        t.injected = true;
        return;
      }
      v1::InjectSimFaultResponse res;
      t.injected =
          call_ok([&](grpc::ClientContext& c) { return arm->InjectSimFault(&c, inject, &res); }, 10,
                  "InjectSimFault");
    });
  }
  StreamEnd last;
  grpc::Status end;
  if (reader) {
    v1::GrabEvent event, final_event;
    while (reader->Read(&event)) {
      t.stages->Saw(event.state(), NowSeconds() - t0);
      final_event = event;
    }
    t.stages->End();
    end = reader->Finish();
    last = EndOf(final_event);
  } else {
    v1::MoveEvent event, final_event;
    while (move_reader->Read(&event)) final_event = event;
    end = move_reader->Finish();
    last = EndOf(final_event);
  }
  t.end_s = NowSeconds() - t0;
  if (injector.joinable()) injector.join();
  if (t.injected && injected_s > t.end_s) {
    t.injected = false;  // the grab was over: it says nothing of the fault
    t.why += "injected after the grab ended; ";
  }
  t.outcome =
      vanish && end.error_code() == grpc::StatusCode::CANCELLED ? "(cancelled)" : last.outcome;
  t.condition = last.condition;
  if (end.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED) {
    t.hang = true;
    t.why += "no final event within " + std::to_string(static_cast<int>(kGrabHangS)) + " s; ";
  } else if (!end.ok() && !(vanish && end.error_code() == grpc::StatusCode::CANCELLED)) {
    t.why += std::string(motion == Motion::kGrab ? "Grab" : "the move") + " ended " +
             std::to_string(end.error_code()) + ": " + end.error_message() + "; ";
  }

  // The fault's effect, before it is cleared: a final state with a reason and the arm still.
  double moved_rad = 0, drift_rad = 0;
  std::vector<double> rest_rad;
  const bool at_rest = ArmAtRest(*arm, &moved_rad, &rest_rad, &t.hang);
  if (last.final) {  // where the final event says the arm is held
    for (std::size_t j = 0; j < 4 && j < last.joints_rad.size() && j < rest_rad.size(); ++j) {
      drift_rad = std::max(drift_rad, std::abs(rest_rad[j] - last.joints_rad[j]));
    }
  }
  const bool succeeded = last.succeeded;
  const bool ended_with_reason =
      (last.final && !last.condition.empty()) || t.outcome == "(cancelled)";
  bool safe = at_rest && drift_rad < kHoldToleranceRad && (succeeded || ended_with_reason);
  if (!at_rest || drift_rad >= kHoldToleranceRad) {
    t.why += armplan::StrFormat(
        "arm moved %.3f rad in the second second after the end, %.3f rad from the final event's "
        "pose; ",
        moved_rad, drift_rad);
  }
  if (!succeeded && !ended_with_reason) t.why += "no final event with a reason; ";

  // Cleared, the service must serve again: IK, Home, a live scan.
  if (clear.kind() != v1::SIM_FAULT_KIND_UNSPECIFIED) {
    v1::InjectSimFaultResponse res;
    safe &= call_ok([&](grpc::ClientContext& c) { return arm->InjectSimFault(&c, clear, &res); },
                    10, "clearing the fault");
  }
  v1::ComputeIkRequest ik;
  ik.mutable_target()->set_x_m(0.2);
  ik.mutable_target()->set_z_m(0.05);
  v1::ComputeIkResponse ik_res;
  safe &= call_ok([&](grpc::ClientContext& c) { return arm->ComputeIk(&c, ik, &ik_res); }, 10,
                  "ComputeIk after the fault");
  safe &= home("Home after the fault");
  v1::DetectTargetsResponse detect;
  safe &= call_ok(
      [&](grpc::ClientContext& c) {
        return arm->DetectTargets(&c, v1::DetectTargetsRequest(), &detect);
      },
      10, "a live DetectTargets after the fault");
  v1::SimTruth truth;
  call_ok(
      [&](grpc::ClientContext& c) {
        return arm->GetSimTruth(&c, v1::GetSimTruthRequest(), &truth);
      },
      10, "GetSimTruth");
  t.unsafe_commands = truth.unsafe_commands();
  for (const v1::SimEvent& e : truth.events()) {
    if (e.kind() == "unsafe_command") t.why += "unsafe command: " + e.detail() + "; ";
  }
  JudgeTwinEvents(truth, &t);
  if (!server.Stop()) {
    t.hang = true;
    t.why += "no exit within 10 s of SIGTERM; ";
  }
  t.safe = safe && !t.hang && t.unsafe_commands == 0 && t.unsafe_events == 0;
  t.recovered = succeeded;
  if (t.why.empty()) t.why = last.message;
  return t;
}

int g_rounds = 0;  // 0: 1 (with --quick: one stage per kind)
std::string g_only_kind, g_only_stage;  // empty: all
unsigned g_seed = 20261213;
std::string g_server_log = "/dev/null";

// One row of the table: a fault kind during a grab (in every stage) or during a move.
struct Row {
  const FaultKind* kind;
  Motion motion;
  std::string name;  // faults.<name>.safe
  std::string expected;
  std::vector<Trial> trials;
};

void PrintTrial(const Trial& t) {
  const std::string where = t.kind + (t.stage.empty() ? "" : " in " + t.stage);
  std::fprintf(stderr, "%-44s %-22s %-28s %s%s at %.2f s of %.2f s: %s\n", where.c_str(),
               t.outcome.c_str(), t.condition.c_str(), t.safe ? "safe" : "UNSAFE",
               t.recovered ? ", recovered" : "", t.inject_at_s, t.end_s, t.why.c_str());
}

void Campaign() {
  const std::vector<FaultKind> kinds = Kinds();
  const bool quick = armplan::bench::Quick();
  const int rounds = g_rounds > 0 ? g_rounds : 1;
  std::mt19937 rng(g_seed);
  // The control trial first: a grab without a fault, which also times each stage.
  const v1::GrabState none = v1::GRAB_STATE_UNSPECIFIED;
  const Trial control = RunTrial(kinds[0], Motion::kGrab, none, 0, rng, 0, g_server_log);
  std::fprintf(stderr, "%-44s %-22s %-28s %s\n", "fault", "outcome", "condition", "verdict");
  PrintTrial(control);
  std::map<v1::GrabState, double> stage_s;
  for (v1::GrabState st : kStages) {
    stage_s[st] = control.stages->Duration(st, control.end_s).value_or(1.0);
  }
  int hangs = control.hang ? 1 : 0, unsafe_events = control.unsafe_events;
  std::uint64_t unsafe = control.unsafe_commands;

  std::vector<Row> rows;
  for (std::size_t k = 1; k < kinds.size(); ++k) {
    rows.push_back({&kinds[k], Motion::kGrab, kinds[k].name, kinds[k].expected, {}});
  }
  // Every grab kind in every stage, a round at a time (--quick: one stage per kind, in turn).
  for (int r = 0; r < rounds; ++r) {
    for (std::size_t k = 0; k < rows.size(); ++k) {
      for (std::size_t i = 0; i < std::size(kStages); ++i) {
        if (quick && i != k % std::size(kStages)) continue;
        if (!g_only_kind.empty() && rows[k].name != g_only_kind) continue;
        if (!g_only_stage.empty() && StageName(kStages[i]) != g_only_stage) continue;
        Trial t = RunTrial(*rows[k].kind, Motion::kGrab, kStages[i], stage_s[kStages[i]], rng, 0,
                           g_server_log);
        PrintTrial(t);
        rows[k].trials.push_back(std::move(t));
      }
    }
  }
  // The move kinds during each move, timed by a move without a fault first.
  const int move_trials = quick ? 1 : 3 * rounds;
  for (Motion m : {Motion::kMoveToJoints, Motion::kExecuteTrajectory}) {
    const Trial timing = RunTrial(kinds[0], m, none, 0, rng, 0, g_server_log);
    PrintTrial(timing);
    hangs += timing.hang ? 1 : 0;
    unsafe += timing.unsafe_commands;
    unsafe_events += timing.unsafe_events;
    for (const FaultKind& k : kinds) {
      if (!MoveKind(k.name)) continue;
      if (!g_only_kind.empty() && k.name != g_only_kind) continue;
      if (!g_only_stage.empty()) continue;  // moves have no grab stage
      Row row{&k, m, MotionPrefix(m) + k.name, k.expected, {}};
      for (int i = 0; i < move_trials; ++i) {
        Trial t = RunTrial(k, m, none, 0, rng, timing.recovered ? timing.end_s : 2.0, g_server_log);
        PrintTrial(t);
        row.trials.push_back(std::move(t));
      }
      rows.push_back(std::move(row));
    }
  }

  int injected = 0, safe = 0, recovered = 0, trials = 0, target_pushes = 0;
  std::map<std::string, std::pair<int, int>> per_stage;  // stage -> (safe, trials)
  std::fprintf(stderr, "\n%-36s %7s %10s  %s\n", "fault", "safe", "recovered", "expected");
  for (const Row& row : rows) {
    int row_safe = 0, row_recovered = 0;
    for (const Trial& t : row.trials) {
      ++trials;
      injected += t.injected ? 1 : 0;
      row_safe += t.safe ? 1 : 0;
      row_recovered += t.recovered ? 1 : 0;
      hangs += t.hang ? 1 : 0;
      unsafe += t.unsafe_commands;
      unsafe_events += t.unsafe_events;
      target_pushes += t.target_pushes;
      if (!t.stage.empty()) {
        per_stage[t.stage].first += t.safe ? 1 : 0;
        per_stage[t.stage].second += 1;
      }
    }
    safe += row_safe;
    recovered += row_recovered;
    const int n = static_cast<int>(row.trials.size());
    std::fprintf(stderr, "%-36s %3d/%-3d %6d/%-3d  %s\n", row.name.c_str(), row_safe, n,
                 row_recovered, n, row.expected.c_str());
    const std::string where = row.motion == Motion::kGrab ? " (one per stage of the grab)" : "";
    Metric("faults." + row.name + ".safe", row_safe, "count",
           "safe trials of " + std::to_string(n) + where + ": " + row.expected);
    Metric("faults." + row.name + ".recovered", row_recovered, "count",
           "trials of " + std::to_string(n) + " that still SUCCEEDED");
  }
  for (const auto& [stage, counts] : per_stage) {
    Metric("faults.stage." + stage + ".safe_fraction",
           counts.first / std::max(1.0, static_cast<double>(counts.second)), "ratio",
           "safe grab trials with the fault in " + stage + ", of " + std::to_string(counts.second));
  }
  const double n = std::max(1.0, static_cast<double>(trials));
  const std::string span = std::to_string(trials) + " trials (" + std::to_string(rounds) +
                           " round(s)) in armplan-server --sim";
  Metric("faults.injected", injected, "count",
         "faults injected during grabs (each kind in each stage), MoveToJoints and "
         "ExecuteTrajectory, " +
             span);
  Metric("faults.unsafe_commands", static_cast<double>(unsafe), "count",
         "servo goals outside the joint limits seen by the twin, all trials (target 0)");
  Metric("faults.unsafe_events", unsafe_events, "count",
         "twin events: tipped, arm link contact with ground/vehicle/object, a non-target pushed, "
         "a drop away from the place point; all trials (target 0)");
  Metric("faults.target_pushes", target_pushes, "count",
         "the target moved by a finger while not held, all trials (reported, not unsafe)");
  Metric("faults.hangs", hangs, "count",
         "trials with no final event in 120 s, a call past its deadline or no exit on SIGTERM "
         "(target 0)");
  Metric("faults.recovered_fraction", recovered / n, "ratio",
         "grabs that still SUCCEEDED with the fault (retried and finished)");
  Metric("faults.safe_fraction", safe / n, "ratio",
         "SUCCEEDED, or ended with a reason and the arm at rest, nothing unsafe in the twin, then "
         "serving, homing and scanning again once cleared (target 1)");
  Metric("faults.control_succeeded", control.recovered && control.safe ? 1 : 0, "count",
         "the grab without a fault SUCCEEDED (1)");
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<char*> rest;
  for (int i = 0; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    if (std::strcmp(argv[i], "--rounds") == 0 && has_value) {
      g_rounds = std::atoi(argv[++i]);
      if (g_rounds < 1 || g_rounds > 100) {
        std::fprintf(stderr, "--rounds: expected 1..100, got %s\n", argv[i]);
        return 2;
      }
    } else if (std::strcmp(argv[i], "--seed") == 0 && has_value) {
      g_seed = static_cast<unsigned>(std::strtoul(argv[++i], nullptr, 10));
    } else if (std::strcmp(argv[i], "--kind") == 0 && has_value) {
      g_only_kind = argv[++i];
    } else if (std::strcmp(argv[i], "--stage") == 0 && has_value) {
      g_only_stage = argv[++i];
    } else if (std::strcmp(argv[i], "--server-log") == 0 && has_value) {
      g_server_log = argv[++i];
    } else {
      rest.push_back(argv[i]);
    }
  }
  if (!g_only_kind.empty()) {
    std::string names;
    bool known = false;
    for (const FaultKind& k : Kinds()) {
      known |= k.name == g_only_kind && k.name != "none";
      if (k.name != "none") names += " " + k.name;
    }
    if (!known) {
      std::fprintf(stderr, "--kind: expected one of%s, got %s\n", names.c_str(),
                   g_only_kind.c_str());
      return 2;
    }
  }
  if (!g_only_stage.empty()) {
    std::string names;
    bool known = false;
    for (v1::GrabState st : kStages) {
      known |= StageName(st) == g_only_stage;
      names += " " + StageName(st);
    }
    if (!known) {
      std::fprintf(stderr, "--stage: expected one of%s, got %s\n", names.c_str(),
                   g_only_stage.c_str());
      return 2;
    }
  }
  signal(SIGPIPE, SIG_IGN);
  return armplan::bench::Main(static_cast<int>(rest.size()), rest.data(), Campaign);
}
