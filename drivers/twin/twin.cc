// The twin's world: MuJoCo loading, the AX-18A servo law, LIDAR rays, ground truth.
#include "drivers/twin/twin.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <numbers>

#include "drivers/twin/internal/twin_object.h"
#include "planner/model/servo_map.h"

namespace armplan::twin {
namespace {

using internal::kArmLink;
using internal::kFingerLeft;
using internal::kFingerRight;
using internal::kObjectRoleBase;
using internal::kWorld;
using internal::RowOf;

// mj_loadXML keeps global parser state.
std::mutex& LoadMutex() {
  static std::mutex m;
  return m;
}

constexpr double kRpmToRadPerS = 2 * std::numbers::pi / 60.0;
constexpr double kRpmPerSpeedUnit = 0.111;  // AX-18A moving speed / present speed unit

// mj_loadXML reads files only: hand it the text through a virtual file.
StatusOr<mjModel*> LoadMjcf(const std::string& mjcf) {
  std::lock_guard lock(LoadMutex());
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* kName = "armplan_twin.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), kName, static_cast<int>(mjcf.size())) != 0) {
    return InternalError("twin: cannot make a MuJoCo virtual file");
  }
  const int f = mj_findFileVFS(vfs.get(), kName);
  std::memcpy(vfs->filedata[f], mjcf.data(), mjcf.size());
  char error[1000] = "";
  mjModel* m = mj_loadXML(kName, vfs.get(), error, sizeof error);
  mj_deleteVFS(vfs.get());
  mj_freeLastXML();  // the parser keeps the last model for mj_saveLastXML; we never save
  if (!m) return InternalError(std::string("twin: MuJoCo refused the model: ") + error);
  return m;
}

}  // namespace

struct Twin::Servo {
  int id = 0;
  std::size_t joint = 0;
  ServoSpec spec;
  int actuator = -1;
  dynamixel::PlantCommand command;
  double setpoint_ticks = 512;  // the moving-speed profile's position
  double torque_n_m = 0;        // motor torque in the servo's own sense (+ = ticks increasing)
  double temperature_c = 25;
  bool was_enabled = false;
};

StatusOr<std::unique_ptr<Twin>> Twin::Create(const ArmModel& model, const hokuyo::SceneFile& scene,
                                             const TwinOptions& options) {
  StatusOr<std::string> mjcf = GenerateMjcf(model, scene, options);
  if (!mjcf.ok()) return mjcf.status();
  std::unique_ptr<Twin> t(new Twin());
  t->model_ = model;
  t->options_ = options;
  t->noise_ = scene.noise;
  t->rng_.seed(scene.noise.seed);
  t->mjcf_ = *mjcf;
  ASSIGN_OR_RETURN(t->m_, LoadMjcf(t->mjcf_));
  t->d_ = mj_makeData(t->m_);
  if (!t->d_) return InternalError("twin: MuJoCo cannot allocate its data");
  RETURN_IF_ERROR(t->FindModelAddresses());
  t->AddServos();
  t->geom_role_.assign(static_cast<std::size_t>(t->m_->ngeom), kWorld);
  for (const char* link : {"turntable", "upper_arm", "forearm", "palm"}) {
    t->geom_role_[static_cast<std::size_t>(mj_name2id(t->m_, mjOBJ_GEOM, link))] = kArmLink;
  }
  t->geom_role_[static_cast<std::size_t>(mj_name2id(t->m_, mjOBJ_GEOM, "finger_right"))] =
      kFingerRight;
  t->geom_role_[static_cast<std::size_t>(mj_name2id(t->m_, mjOBJ_GEOM, "finger_left"))] =
      kFingerLeft;
  t->AddObjects("cylinder", scene.scene.cylinders.size(), &scene.cylinder_physics, 0);
  t->AddObjects("box", scene.scene.boxes.size(), &scene.box_physics, 0);
  t->AddObjects("wall", scene.scene.walls.size(), nullptr, scene.wall_height_m);

  // Start at the neutral pose with the servos holding it.
  if (Status s = t->ResetJoints(model.neutral_rad); !s.ok()) return s;
  return t;
}

Status Twin::FindModelAddresses() {
  const mjModel* m = m_;
  for (std::size_t j = 0; j < kNumJoints; ++j) {
    const int jid = mj_name2id(m, mjOBJ_JOINT, std::string(JointName(j)).c_str());
    if (jid < 0)
      return InternalError("twin: generated model lacks joint " + std::string(JointName(j)));
    joint_qpos_[j] = m->jnt_qposadr[jid];
    joint_dof_[j] = m->jnt_dofadr[jid];
  }
  const int left = mj_name2id(m, mjOBJ_JOINT, "gripper_left");
  lidar_site_ = mj_name2id(m, mjOBJ_SITE, "lidar");
  lidar_body_ = mj_name2id(m, mjOBJ_BODY, "lidar_housing");
  for (const char* geom :
       {"turntable", "upper_arm", "forearm", "palm", "finger_right", "finger_left"}) {
    if (mj_name2id(m, mjOBJ_GEOM, geom) < 0) {
      return InternalError(std::string("twin: generated model lacks geom ") + geom);
    }
  }
  if (left < 0 || lidar_site_ < 0 || lidar_body_ < 0) {
    return InternalError("twin: generated model lacks the left finger joint or the LIDAR");
  }
  left_finger_qpos_ = m->jnt_qposadr[left];
  left_finger_dof_ = m->jnt_dofadr[left];
  return OkStatus();
}

void Twin::AddServos() {
  for (std::size_t j = 0; j < kNumJoints; ++j) {
    for (const ServoSpec& spec : model_.joints[j].servos) {
      Servo s;
      s.id = spec.id;
      s.joint = j;
      s.spec = spec;
      s.actuator = mj_name2id(m_, mjOBJ_ACTUATOR, ("servo" + std::to_string(spec.id)).c_str());
      s.temperature_c = options_.ambient_temperature_c;
      servos_.push_back(s);
    }
  }
}

void Twin::AddObjects(const char* prefix, std::size_t n,
                      const std::vector<hokuyo::ObjectPhysics>* physics, double wall_h) {
  const mjModel* m = m_;
  for (std::size_t i = 0; i < n; ++i) {
    Object o;
    o.name = prefix + std::to_string(i);
    o.is_static = physics ? (*physics)[i].is_static : true;
    o.body = mj_name2id(m, mjOBJ_BODY, o.name.c_str());
    const double h = physics ? (*physics)[i].height_m : wall_h;
    o.rest_z_m = model_.collision.ground_z_m + h / 2;
    if (!o.is_static) {
      const int jnt = m->body_jntadr[o.body];
      o.qpos = m->jnt_qposadr[jnt];
      o.dof = m->jnt_dofadr[jnt];
      const int geom = mj_name2id(m, mjOBJ_GEOM, o.name.c_str());
      geom_role_[static_cast<std::size_t>(geom)] =
          kObjectRoleBase + static_cast<int>(objects_.size());
    }
    const mjtNum* body_pos = RowOf<3>(m->body_pos, o.body);
    o.reference_xy = Eigen::Vector2d(body_pos[0], body_pos[1]);
    if (physics && !o.is_static) {
      // Scene frame (LIDAR) to the world (arm base) frame: a rotation by the mount's yaw.
      const double c = std::cos(model_.lidar_mount.yaw_rad),
                   s = std::sin(model_.lidar_mount.yaw_rad);
      const double vx = (*physics)[i].velocity_x_m_per_s, vy = (*physics)[i].velocity_y_m_per_s;
      o.carry_m_per_s = Eigen::Vector2d(c * vx - s * vy, s * vx + c * vy);
      o.carried = o.carry_m_per_s.squaredNorm() > 0;
    }
    objects_.push_back(o);
  }
}

Twin::~Twin() {
  if (d_) mj_deleteData(d_);
  if (m_) mj_deleteModel(m_);
}

double Twin::time_s() const {
  std::lock_guard lock(mutex_);
  return d_->time;
}

void Twin::AdvanceTo(double t_s) {
  std::lock_guard lock(mutex_);
  // Half a step of slack: t_s reached means no whole step fits before it.
  while (d_->time + 0.5 * m_->opt.timestep < t_s) StepLocked();
}

void Twin::StepLocked() {
  // A carried object slides at its velocity without turning (the conveyor holds it upright).
  for (const Object& o : objects_) {
    if (!o.carried) continue;
    d_->qvel[o.dof] = o.carry_m_per_s.x();
    d_->qvel[o.dof + 1] = o.carry_m_per_s.y();
    d_->qvel[o.dof + 3] = d_->qvel[o.dof + 4] = d_->qvel[o.dof + 5] = 0;
    for (int k = 0; k < 4; ++k) d_->qpos[o.qpos + 3 + k] = o.carry_quat[static_cast<std::size_t>(k)];
  }
  ApplyServoLawLocked();
  mj_step(m_, d_);
  UpdateEventsLocked();
}

double Twin::ServoTicksLocked(const Servo& s) const {
  return JointToTicksExact(model_.servo, s.spec, d_->qpos[joint_qpos_[s.joint]]);
}

// The AX-18A as a DC motor behind a P controller (ROBOTIS e-Manual, AX-18A): the goal moves at
// the moving speed; the error beyond the compliance margin sets the PWM duty over the
// compliance slope; the motor's torque falls linearly with speed to zero at the no-load speed
// (so the servo can never beat 97 rpm); the torque limit caps the current.
void Twin::ApplyServoLawLocked() {
  const double dt = m_->opt.timestep;
  const double rad_per_tick = model_.servo.rad_per_tick();
  const double stall = options_.stall_torque_n_m;
  const double no_load_rad_per_s = options_.no_load_speed_rpm * kRpmToRadPerS;
  for (Servo& s : servos_) {
    const double ticks = ServoTicksLocked(s);
    const double servo_rad_per_s = s.spec.direction * d_->qvel[joint_dof_[s.joint]];
    const dynamixel::PlantCommand& c = s.command;
    double torque = 0;
    if (!c.torque_enabled) {
      s.setpoint_ticks = ticks;
    } else {
      if (!s.was_enabled) s.setpoint_ticks = ticks;  // torque on holds where the horn is
      const double goal =
          std::clamp<double>(c.goal_position_ticks, model_.servo.min_ticks, model_.servo.max_ticks);
      if (c.moving_speed == 0) {
        s.setpoint_ticks = goal;  // "as fast as possible": only the motor limits the speed
      } else {
        const double rpm =
            std::min(options_.no_load_speed_rpm, (c.moving_speed & 0x3FF) * kRpmPerSpeedUnit);
        const double step_ticks = rpm * kRpmToRadPerS / rad_per_tick * dt;
        s.setpoint_ticks += std::clamp(goal - s.setpoint_ticks, -step_ticks, step_ticks);
      }
      const double error = s.setpoint_ticks - ticks;
      const double margin = error > 0 ? c.ccw_compliance_margin : c.cw_compliance_margin;
      const double slope = std::max(1, error > 0 ? c.ccw_compliance_slope : c.cw_compliance_slope);
      const double duty =
          std::copysign(std::clamp((std::abs(error) - margin) / slope, 0.0, 1.0), error);
      const double cap = stall * std::clamp(c.torque_limit, 0, 1023) / 1023.0;
      torque = std::clamp(stall * (duty - servo_rad_per_s / no_load_rad_per_s), -cap, cap);
    }
    s.was_enabled = c.torque_enabled;
    s.torque_n_m = torque;
    d_->ctrl[s.actuator] = s.spec.direction * torque;
    // Winding heat goes with current squared, i.e. with torque squared.
    const double power_w = options_.stall_power_w * (torque / stall) * (torque / stall);
    const double steady_c =
        options_.ambient_temperature_c + options_.thermal_resistance_k_per_w * power_w;
    s.temperature_c += (steady_c - s.temperature_c) * dt / options_.thermal_time_constant_s;
  }
}

Twin::Servo* Twin::FindServo(int id) {
  for (Servo& s : servos_) {
    if (s.id == id) return &s;
  }
  return nullptr;
}
const Twin::Servo* Twin::FindServo(int id) const {
  for (const Servo& s : servos_) {
    if (s.id == id) return &s;
  }
  return nullptr;
}

Status Twin::SetServoCommand(int id, const dynamixel::PlantCommand& command) {
  std::lock_guard lock(mutex_);
  Servo* s = FindServo(id);
  if (!s)
    return NotFoundError("twin: expected a servo ID of the arm config, got " + std::to_string(id));
  // The emulator passes the control table on every tick: judge a goal when it is new.
  const bool new_goal = command.torque_enabled && (!s->command.torque_enabled ||
                                                   command.goal_position_ticks !=
                                                       s->command.goal_position_ticks);
  s->command = command;
  if (new_goal) {
    const JointSpec& joint = model_.joints[s->joint];
    const double q = TicksToJoint(model_.servo, s->spec, command.goal_position_ticks);
    const double tolerance = model_.servo.rad_per_tick();  // the rounding to whole ticks
    if (q < joint.min_rad - tolerance || q > joint.max_rad + tolerance) {
      ++unsafe_commands_;
      char detail[160];
      std::snprintf(detail, sizeof detail,
                    "servo %d goal %d ticks = %.4f rad, outside [%.4f, %.4f] rad", id,
                    command.goal_position_ticks, q, joint.min_rad, joint.max_rad);
      events_.push_back(
          {d_->time, EventKind::kUnsafeCommand, std::string(JointName(s->joint)), detail});
    }
  }
  return OkStatus();
}

std::uint64_t Twin::unsafe_commands() const {
  std::lock_guard lock(mutex_);
  return unsafe_commands_;
}

StatusOr<dynamixel::PlantState> Twin::ServoState(int id) const {
  std::lock_guard lock(mutex_);
  const Servo* s = FindServo(id);
  if (!s)
    return NotFoundError("twin: expected a servo ID of the arm config, got " + std::to_string(id));
  dynamixel::PlantState st;
  st.position_ticks = ServoTicksLocked(*s);
  st.speed_ticks_per_s =
      s->spec.direction * d_->qvel[joint_dof_[s->joint]] / model_.servo.rad_per_tick();
  st.load_fraction = std::clamp(s->torque_n_m / options_.stall_torque_n_m, -1.0, 1.0);
  st.temperature_c = s->temperature_c;
  st.voltage_v = 12;
  return st;
}

std::vector<int> Twin::ServoIds() const {
  std::vector<int> ids;
  for (const Servo& s : servos_) ids.push_back(s.id);
  return ids;
}

Status Twin::CommandJoints(const JointVector& q_rad, int moving_speed, int torque_limit) {
  StatusOr<std::vector<ServoGoal>> goals = JointsToServoGoals(model_, q_rad);
  if (!goals.ok()) return goals.status();
  std::lock_guard lock(mutex_);
  for (const ServoGoal& g : *goals) {
    Servo* s = FindServo(g.id);
    s->command.goal_position_ticks = g.ticks;
    s->command.moving_speed = moving_speed;
    s->command.torque_limit = torque_limit;
    s->command.torque_enabled = true;
  }
  return OkStatus();
}

Status Twin::ResetJoints(const JointVector& q_rad) {
  StatusOr<std::vector<ServoGoal>> goals = JointsToServoGoals(model_, q_rad);
  if (!goals.ok()) return goals.status();
  std::lock_guard lock(mutex_);
  for (std::size_t j = 0; j < kNumJoints; ++j) {
    d_->qpos[joint_qpos_[j]] = q_rad[j];
    d_->qvel[joint_dof_[j]] = 0;
  }
  d_->qpos[left_finger_qpos_] = q_rad[static_cast<std::size_t>(Joint::kGripper)];
  d_->qvel[left_finger_dof_] = 0;
  mj_forward(m_, d_);
  for (const ServoGoal& g : *goals) {
    Servo* s = FindServo(g.id);
    s->command.goal_position_ticks = g.ticks;
    s->command.torque_enabled = true;
    s->setpoint_ticks = ServoTicksLocked(*s);
    s->was_enabled = true;
  }
  return OkStatus();
}

JointVector Twin::JointPositions() const {
  std::lock_guard lock(mutex_);
  JointVector q{};
  for (std::size_t j = 0; j < kNumJoints; ++j) q[j] = d_->qpos[joint_qpos_[j]];
  return q;
}

double Twin::TrueRangeLocked(double angle_rad) const {
  const double* origin = RowOf<3>(d_->site_xpos, lidar_site_);
  const double* r = RowOf<9>(d_->site_xmat, lidar_site_);
  const double cx = std::cos(angle_rad), sx = std::sin(angle_rad);
  // Direction (cos a, sin a, 0) in the LIDAR frame, turned into the world.
  const mjtNum dir[3] = {r[0] * cx + r[1] * sx, r[3] * cx + r[4] * sx, r[6] * cx + r[7] * sx};
  int geom = -1;
  // The LIDAR sits inside its housing: exclude that body, see everything else.
  const mjtNum dist = mj_ray(m_, d_, origin, dir, nullptr, 1, lidar_body_, &geom);
  return dist < 0 ? std::numeric_limits<double>::infinity() : dist;
}

double Twin::TrueRange(double angle_rad) const {
  std::lock_guard lock(mutex_);
  return TrueRangeLocked(angle_rad);
}

void Twin::CastScan(const hokuyo::SensorParameters& sensor, std::vector<std::uint32_t>* readings) {
  std::lock_guard lock(mutex_);
  const int n = sensor.amax - sensor.amin + 1;
  readings->resize(static_cast<std::size_t>(std::max(n, 0)));
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double step_rad = 2 * std::numbers::pi / sensor.ares;
  // Same conversion as hokuyo::AnalyticSceneSource: code 1 no object, 2 too near.
  for (int k = 0; k < n; ++k) {
    const double truth_m = TrueRangeLocked((sensor.amin + k - sensor.afrt) * step_rad);
    std::uint32_t value = 1;
    if (std::isfinite(truth_m) && truth_m <= noise_.max_range_m) {
      const double mm = std::round((truth_m + noise_.bias_m + noise_.sigma_m * gauss(rng_)) * 1000);
      value = mm < sensor.dmin_mm
                  ? 2u
                  : static_cast<std::uint32_t>(std::min<double>(mm, sensor.dmax_mm));
    }
    (*readings)[static_cast<std::size_t>(k)] = value;
  }
}

std::vector<ObjectState> Twin::Objects() const {
  std::lock_guard lock(mutex_);
  std::vector<ObjectState> out;
  for (const Object& o : objects_) {
    ObjectState s;
    s.name = o.name;
    s.is_static = o.is_static;
    const double* p = RowOf<3>(d_->xpos, o.body);
    const double* q = RowOf<4>(d_->xquat, o.body);
    s.position_m = Eigen::Vector3d(p[0], p[1], p[2]);
    s.orientation = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
    s.tilt_rad = std::acos(std::clamp(RowOf<9>(d_->xmat, o.body)[8], -1.0, 1.0));
    if (o.dof >= 0) {
      s.speed_m_per_s =
          Eigen::Vector3d(d_->qvel[o.dof], d_->qvel[o.dof + 1], d_->qvel[o.dof + 2]).norm();
    }
    s.grasped = o.grasped;
    s.tipped = o.tipped;
    out.push_back(s);
  }
  return out;
}

StatusOr<Eigen::Isometry3d> Twin::BodyPose(const std::string& body) const {
  std::lock_guard lock(mutex_);
  const int id = mj_name2id(m_, mjOBJ_BODY, body.c_str());
  if (id < 0) return NotFoundError("twin: expected a body name, got '" + body + "'");
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    t.translation()[r] = RowOf<3>(d_->xpos, id)[r];
    for (int c = 0; c < 3; ++c) t.linear()(r, c) = RowOf<9>(d_->xmat, id)[3 * r + c];
  }
  return t;
}

StatusOr<Eigen::Vector3d> Twin::SitePosition(const std::string& site) const {
  std::lock_guard lock(mutex_);
  const int id = mj_name2id(m_, mjOBJ_SITE, site.c_str());
  if (id < 0) return NotFoundError("twin: expected a site name, got '" + site + "'");
  const double* p = RowOf<3>(d_->site_xpos, id);
  return Eigen::Vector3d(p[0], p[1], p[2]);
}

}  // namespace armplan::twin
