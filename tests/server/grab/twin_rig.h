// Test rig: the real GrabController in lockstep with the MuJoCo twin (as the grab campaign,
// tests/perf/grab_campaign.cc, runs it): servo I/O straight to the twin's control tables, scans
// cast in the twin, a ManualClock whose advance steps the twin. Judged by the twin's truth.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "drivers/twin/twin.h"
#include "planner/model/servo_map.h"
#include "server/grab/clock.h"
#include "server/grab/grab_controller.h"
#include "server/grab/scan_source.h"
#include "server/grab/servo_io.h"
#include "tests/server/grab/twin_io.h"

namespace armplan::grab::testing {

//! One grab of the nearest cylinder in a twin scene, to place_m; then the twin's truth.
struct TwinGrab {
  StatusOr<GrabResult> result = Status(StatusCode::kInternal, "not run");
  std::vector<twin::ObjectState> objects;  //!< After a second of rest.
  std::vector<twin::TwinEvent> events;
  std::vector<GrabEvent> grab_events;
  //! The twin's truth just before the Grab, and when GRIP began (empty without a GRIP).
  std::vector<twin::ObjectState> at_start, at_grip;
  double grip_s = -1, released_s = -1;  //!< Simulated time GRIP began, RELEASE ended.
  //! With TwinGrabHooks::stop_on_condition: the Home after the stop, and its events.
  StatusOr<GrabResult> home = Status(StatusCode::kInternal, "not run");
  std::vector<GrabEvent> home_events;
  std::vector<twin::ObjectState> objects_at_stop;  //!< As the stopped grab returned.
  //! The events on object `name` (pushed, tipped, or an arm collision naming it), as text.
  std::string EventsOn(const std::string& name) const {
    std::string out;
    for (const twin::TwinEvent& e : events) {
      if (e.object == name ||
          (e.kind == twin::EventKind::kCollision && e.detail.find(name) != std::string::npos)) {
        char t[32];
        std::snprintf(t, sizeof t, "t=%.2f ", e.time_s);
        out += std::string(" [") + t + twin::EventKindName(e.kind) + " " + e.object + " " +
               e.detail + "]";
      }
    }
    return out;
  }
};

// The twin scene: cylinders at arm-frame positions (the LIDAR is 0.10 m behind the yaw axis);
// static ones are posts.
inline hokuyo::SceneFile TwinScene(const ArmModel& model,
                                   const std::vector<std::pair<Eigen::Vector3d, bool>>& cylinders,
                                   unsigned seed) {
  hokuyo::SceneFile scene;
  scene.noise.sigma_m = 0.005;
  scene.noise.seed = seed;
  const double lx = -model.lidar_mount.x_m, ly = -model.lidar_mount.y_m;
  for (const auto& [c, is_static] : cylinders) {
    scene.scene.cylinders.push_back({c.x() + lx, c.y() + ly, c.z()});
    hokuyo::ObjectPhysics p = hokuyo::kDefaultCylinderPhysics;
    p.is_static = is_static;
    scene.cylinder_physics.push_back(p);
  }
  scene.scene.walls.push_back({2.0, -3.0, 2.0, 3.0});
  return scene;
}

inline Eigen::Vector3d AtBearing(double reach_m, double bearing_rad, double radius_m) {
  return {reach_m * std::cos(bearing_rad), reach_m * std::sin(bearing_rad), radius_m};
}

//! A Stop (holding position) the moment the grab emits this condition (e.g.
//! "load_threshold_reached": just into LIFT), then a Home, as the fault campaign's client that
//! vanishes and the user who homes after it. Empty: the grab runs to its end.
struct TwinGrabHooks {
  std::string stop_on_condition;
  double stop_delay_s = 0;  //!< Simulated time after the condition.
};

inline TwinGrab RunTwinGrab(const ArmModel& model, const hokuyo::SceneFile& scene,
                            const Eigen::Vector2d& place_m, const GrabOptions& options = {},
                            const TwinGrabHooks& hooks = {}) {
  TwinGrab out;
  auto created = twin::Twin::Create(model, scene, {});
  if (!created.ok()) {
    out.result = created.status();
    return out;
  }
  twin::Twin& tw = **created;
  ManualClock clock(0);
  // A stop hook's Stop lands on the first clock step past its time, on the controller's own
  // thread: a thread watching the clock stopped later in simulated time the busier the machine
  // (LetGoTest's 0.14 s stop then came after the grip held).
  GrabController* stop_target = nullptr;
  double stop_at_s = std::numeric_limits<double>::infinity();
  clock.SetOnAdvance([&](double, double to_s) {
    tw.AdvanceTo(to_s);
    if (stop_target != nullptr && to_s >= stop_at_s) {
      stop_at_s = std::numeric_limits<double>::infinity();
      (void)stop_target->Stop(StopMode::kHoldPosition);
    }
  });
  TwinServoIo io(model, tw);
  TwinScans scans(tw, clock);
  auto controller = GrabController::Create(model, io, &scans, clock, options);
  if (!controller.ok()) {
    out.result = controller.status();
    return out;
  }
  stop_target = controller->get();
  auto home = (*controller)->Home({});
  if (!home.ok() || home->outcome != GrabOutcome::kSucceeded) {
    out.result = home.ok() ? InternalError("home: " + home->message) : home.status();
    return out;
  }
  out.at_start = tw.Objects();
  bool stop_armed = false;
  out.result = (*controller)
                   ->Grab(GrabRequest::Nearest(Eigen::Vector3d(place_m.x(), place_m.y(), 0)),
                          [&](const GrabEvent& e) {
                            out.grab_events.push_back(e);
                            if (e.state == GrabState::kGrip && out.grip_s < 0) {
                              out.grip_s = e.time_s;
                              out.at_grip = tw.Objects();
                            }
                            if (e.previous == GrabState::kRelease && out.released_s < 0)
                              out.released_s = e.time_s;
                            if (!hooks.stop_on_condition.empty() &&
                                e.condition == hooks.stop_on_condition && !stop_armed) {
                              stop_armed = true;
                              stop_at_s = e.time_s + hooks.stop_delay_s;
                            }
                          });
  stop_at_s = std::numeric_limits<double>::infinity();
  if (!hooks.stop_on_condition.empty()) {
    out.objects_at_stop = tw.Objects();
    out.home = (*controller)->Home([&](const GrabEvent& e) {
      out.home_events.push_back(e);
      if (e.previous == GrabState::kRelease && out.released_s < 0) out.released_s = e.time_s;
    });
  }
  tw.Step(1.0);  // let it come to rest
  out.objects = tw.Objects();
  out.events = tw.DrainEvents();
  return out;
}

}  // namespace armplan::grab::testing
