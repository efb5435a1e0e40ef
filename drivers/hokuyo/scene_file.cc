// Loads the emulator's scene YAML (format in docs/LIDAR.md), strictly: unknown keys are errors.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "drivers/hokuyo/emulator.h"

namespace armplan::hokuyo {
namespace {

struct Ctx {
  std::string source;
  Status error;
  bool failed() const { return !error.ok(); }
  void Fail(const std::string& key, const std::string& msg) {
    if (!failed()) error = InvalidArgumentError(source + ": " + key + ": " + msg);
  }
};

void CheckKeys(const YAML::Node& node, const std::string& where,
               const std::set<std::string>& allowed, Ctx* ctx) {
  if (!node.IsMap()) return ctx->Fail(where, "expected a map");
  for (const auto& kv : node) {
    const std::string key = kv.first.as<std::string>();
    if (!allowed.count(key)) ctx->Fail(where + "." + key, "unknown key");
  }
}

double Number(const YAML::Node& map, const std::string& key, const std::string& where, Ctx* ctx,
              bool positive) {
  const YAML::Node n = map[key];
  if (!n) {
    ctx->Fail(where + "." + key, "missing");
    return 0;
  }
  double v = 0;
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    ctx->Fail(where + "." + key, "expected a number, got '" + n.as<std::string>("?") + "'");
    return 0;
  }
  if (!std::isfinite(v) || (positive && v <= 0)) {
    ctx->Fail(where + "." + key, std::string("expected a finite number") +
                                     (positive ? " > 0" : "") + ", got " + n.as<std::string>("?"));
  }
  return v;
}

// The optional physical keys of a cylinder or box (height, mass, friction, static).
ObjectPhysics Physics(const YAML::Node& map, const std::string& where, ObjectPhysics out,
                      Ctx* ctx) {
  if (map["height_m"]) out.height_m = Number(map, "height_m", where, ctx, true);
  if (map["mass_kg"]) out.mass_kg = Number(map, "mass_kg", where, ctx, true);
  if (map["friction"]) out.friction = Number(map, "friction", where, ctx, true);
  if (const YAML::Node s = map["static"]) {
    try {
      out.is_static = s.as<bool>();
    } catch (const YAML::Exception&) {
      ctx->Fail(where + ".static", "expected true or false, got '" + s.as<std::string>("?") + "'");
    }
  }
  return out;
}

// The noise: section (sigma, bias, seed, range).
void ParseNoise(const YAML::Node& noise, NoiseModel* out, Ctx* ctx) {
  CheckKeys(noise, "noise", {"sigma_m", "bias_m", "seed", "max_range_m"}, ctx);
  if (noise["sigma_m"]) out->sigma_m = Number(noise, "sigma_m", "noise", ctx, false);
  if (noise["bias_m"]) out->bias_m = Number(noise, "bias_m", "noise", ctx, false);
  if (noise["max_range_m"]) out->max_range_m = Number(noise, "max_range_m", "noise", ctx, true);
  if (noise["seed"]) out->seed = noise["seed"].as<std::uint64_t>();
  if (out->sigma_m < 0) ctx->Fail("noise.sigma_m", "expected >= 0, got a negative value");
}

// root[key] when it is absent or a list; a failure (and no entries to read) otherwise.
YAML::Node List(const YAML::Node& root, const char* key, Ctx* ctx) {
  const YAML::Node n = root[key];
  if (n && !n.IsSequence()) ctx->Fail(key, "expected a list");
  return n;
}

// A cylinder's optional velocity_m_per_s: [vx, vy], slow: a target the arm is meant to follow,
// not a thrown one.
void ParseCylinderVelocity(const YAML::Node& v, const std::string& where, ObjectPhysics* physics,
                           Ctx* ctx) {
  bool ok = v.IsSequence() && v.size() == 2;
  double vx = 0, vy = 0;
  try {
    if (ok) vx = v[0].as<double>(), vy = v[1].as<double>();
  } catch (const YAML::Exception&) {
    ok = false;
  }
  if (!ok || !std::isfinite(vx) || !std::isfinite(vy) || std::hypot(vx, vy) > 0.5) {
    ctx->Fail(where + ".velocity_m_per_s", "expected [vx, vy] with a speed of at most 0.5 m/s");
  } else if (physics->is_static && (vx != 0 || vy != 0)) {
    ctx->Fail(where + ".velocity_m_per_s", "expected a free cylinder (static: false)");
  } else {
    physics->velocity_x_m_per_s = vx;
    physics->velocity_y_m_per_s = vy;
  }
}

void ParseCylinders(const YAML::Node& cyl, SceneFile* out, Ctx* ctx) {
  for (std::size_t i = 0; i < cyl.size(); ++i) {
    const std::string w = "cylinders[" + std::to_string(i) + "]";
    CheckKeys(
        cyl[i], w,
        {"x_m", "y_m", "radius_m", "height_m", "mass_kg", "friction", "static", "velocity_m_per_s"},
        ctx);
    out->scene.cylinders.push_back({Number(cyl[i], "x_m", w, ctx, false),
                                    Number(cyl[i], "y_m", w, ctx, false),
                                    Number(cyl[i], "radius_m", w, ctx, true)});
    out->cylinder_physics.push_back(Physics(cyl[i], w, kDefaultCylinderPhysics, ctx));
    if (const YAML::Node v = cyl[i]["velocity_m_per_s"]) {
      ParseCylinderVelocity(v, w, &out->cylinder_physics.back(), ctx);
    }
  }
}

void ParseBoxes(const YAML::Node& boxes, SceneFile* out, Ctx* ctx) {
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    const std::string w = "boxes[" + std::to_string(i) + "]";
    CheckKeys(boxes[i], w,
              {"x_m", "y_m", "size_x_m", "size_y_m", "yaw_rad", "height_m", "mass_kg", "friction",
               "static"},
              ctx);
    perception::SceneBox b;
    b.center_x_m = Number(boxes[i], "x_m", w, ctx, false);
    b.center_y_m = Number(boxes[i], "y_m", w, ctx, false);
    b.size_x_m = Number(boxes[i], "size_x_m", w, ctx, true);
    b.size_y_m = Number(boxes[i], "size_y_m", w, ctx, true);
    if (boxes[i]["yaw_rad"]) b.yaw_rad = Number(boxes[i], "yaw_rad", w, ctx, false);
    out->scene.boxes.push_back(b);
    out->box_physics.push_back(Physics(boxes[i], w, kDefaultBoxPhysics, ctx));
  }
}

void ParseWalls(const YAML::Node& walls, SceneFile* out, Ctx* ctx) {
  for (std::size_t i = 0; i < walls.size(); ++i) {
    const std::string w = "walls[" + std::to_string(i) + "]";
    CheckKeys(walls[i], w, {"x1_m", "y1_m", "x2_m", "y2_m"}, ctx);
    out->scene.walls.push_back(
        {Number(walls[i], "x1_m", w, ctx, false), Number(walls[i], "y1_m", w, ctx, false),
         Number(walls[i], "x2_m", w, ctx, false), Number(walls[i], "y2_m", w, ctx, false)});
  }
}

// The sections in file order; ctx keeps the first failure.
void ParseScene(const YAML::Node& root, SceneFile* out, Ctx* ctx) {
  CheckKeys(root, "scene", {"frame", "noise", "cylinders", "boxes", "walls", "wall_height_m"}, ctx);
  if (root["wall_height_m"]) {
    out->wall_height_m = Number(root, "wall_height_m", "scene", ctx, true);
  }
  if (root["frame"] && root["frame"].as<std::string>() != "lidar") {
    ctx->Fail("frame", "expected 'lidar', got '" + root["frame"].as<std::string>() + "'");
  }
  if (const YAML::Node noise = root["noise"]) ParseNoise(noise, &out->noise, ctx);
  if (const YAML::Node cyl = List(root, "cylinders", ctx); cyl && cyl.IsSequence()) {
    ParseCylinders(cyl, out, ctx);
  }
  if (const YAML::Node boxes = List(root, "boxes", ctx); boxes && boxes.IsSequence()) {
    ParseBoxes(boxes, out, ctx);
  }
  if (const YAML::Node walls = List(root, "walls", ctx); walls && walls.IsSequence()) {
    ParseWalls(walls, out, ctx);
  }
}

}  // namespace

StatusOr<SceneFile> ParseSceneYaml(const std::string& yaml_text, const std::string& source_name) {
  Ctx ctx{source_name, OkStatus()};
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    return InvalidArgumentError(source_name + ": YAML: " + e.what());
  }
  SceneFile out;
  if (!root || root.IsNull())
    return InvalidArgumentError(source_name + ": expected a map, got nothing");
  try {
    ParseScene(root, &out, &ctx);
  } catch (const YAML::Exception& e) {
    ctx.Fail("scene", std::string("YAML: ") + e.what());
  }
  if (ctx.failed()) return ctx.error;
  return out;
}

StatusOr<SceneFile> LoadSceneFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFoundError("scene file " + path + ": cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseSceneYaml(ss.str(), path);
}

}  // namespace armplan::hokuyo
