#!/usr/bin/python3
"""Self-calibration against perturbed twins (issue 17, docs/CALIBRATION.md "calibrate auto").

For each perturbed true arm (tests/integration/perturbed_arms.py, fixed seeds): a short static
grab campaign with the nominal config, `calibrate auto` from the hand-off pose, then the same
campaign with the written config. Every run is a real `armplan-server --sim --sim-arm TRUE.yaml`
(2 x real time) driven through the Python client; grabs are judged by the twin's truth.

  build/tests/perf/armplan_bench_calib_auto [--quick] --metrics_out=FILE
(installed there by tests/perf/CMakeLists.txt; scripts/bench --no-build --only calib_auto)
"""
import json
import math
import pathlib
import random
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[2]
if not (ROOT / "tests" / "integration" / "perturbed_arms.py").is_file():  # build/tests/perf
    ROOT = pathlib.Path(__file__).resolve().parents[3]
sys.path[:0] = [str(ROOT / "tests" / "integration")]

import conftest  # noqa: E402  (the client path, the server binary)
import perturbed_arms as pa  # noqa: E402
import test_grab_sim  # noqa: E402
from armplan import ArmPlannerClient, ArmplanError  # noqa: E402
from armplan._generated import pb  # noqa: E402

SEEDS = [3, 5, 8]
QUICK_SEEDS = [3]
GRABS_PER_CONFIG = 5
QUICK_GRABS = 2
PLACE_TOLERANCE_M = 0.025  # the tube upright within this of the place point, true base frame

# Parameter groups of docs/CALIBRATION.md, judged against the true arm (largest |error|).
GROUPS = {
    "lengths_m": ["geometry.shoulder_offset_m", "geometry.upper_arm_m", "geometry.forearm_m"],
    "shoulder_elevation_rad": ["geometry.shoulder_elevation_rad"],
    "zero_offsets_rad": ["joints.base_yaw.zero_offset_rad", "joints.shoulder.zero_offset_rad",
                         "joints.elbow.zero_offset_rad"],
    "lidar_xy_m": ["lidar_mount.x_m", "lidar_mount.y_m"],
    "lidar_yaw_rad": ["lidar_mount.yaw_rad"],
    # How far the second servo of a mirrored pair is off the first (each arm has one pair
    # mismatched by 2-6 ticks, perturbed_arms.perturbed).
    "pair_mismatch_rad": ["joints.shoulder.pair_mismatch_rad", "joints.elbow.pair_mismatch_rad"],
}


class Server(test_grab_sim.SimServer):
    """SimServer with a config of its own (the nominal one or the written one)."""

    def __init__(self, config, *extra_args):
        import subprocess
        self.client_options = {}
        self.log = tempfile.NamedTemporaryFile("w+", prefix="armplan_calib_", suffix=".log")
        self.proc = subprocess.Popen(
            [conftest.SERVER_BIN, "--config", str(config), "--listen", "127.0.0.1:0", "--sim",
             "--sim-speed", test_grab_sim.SPEED, *extra_args],
            stdout=subprocess.PIPE, stderr=self.log, text=True)
        self.address = self._wait_listening(timeout_s=30.0)
        self._wait_serving(timeout_s=20.0)


def group_errors(params, truth):
    return {g: max(abs(params[k] - truth[k]) for k in keys) for g, keys in GROUPS.items()}


def calibrate(true_doc, work):
    """calibrate auto on a twin of true_doc started at the hand-off pose; returns the final
    event and the written config's path (None when it did not fit)."""
    doc = json.loads(json.dumps(true_doc))
    scene, arm = work / "hand_off_scene.yaml", work / "true_hand_off.yaml"
    pa.hand_off_scene(doc, scene)
    pa.save(doc, arm)
    s = Server(conftest.CONFIG, "--sim-arm", str(arm), "--scene", str(scene))
    final = None
    try:
        with ArmPlannerClient(s.address, timeout_s=60.0) as c:
            time.sleep(0.5)  # the tube settles between the open jaws
            below, above = pa.tube_extent(c, doc)
            for e in c.calibrate_auto(tube_below_m=below, tube_above_m=above):
                if e.final:
                    final = e
    finally:
        s.stop()
    if final is None or not final.HasField("report") or not final.report.calibrated_config_yaml:
        return final, None
    out = work / "calibrated.yaml"
    out.write_text(final.report.calibrated_config_yaml)
    return final, out


def campaign(config, true_doc, work, trials, seed):
    """Static grabs of a 30 mm tube at random places in reach; successes judged by the twin."""
    rng = random.Random(seed)
    arm = work / "true_arm.yaml"
    pa.save(true_doc, arm)
    ok = 0
    for k in range(trials):
        # Off the upper arm's shadow at neutral (about +-11 deg of ahead); placed mirrored.
        reach = rng.uniform(0.2, 0.28)
        bearing = rng.uniform(0.3, 0.7) * rng.choice((-1, 1))
        x, y = reach * math.cos(bearing), reach * math.sin(bearing)
        place = (reach * math.cos(-bearing), reach * math.sin(-bearing), 0.0)
        lx, ly = pa.to_lidar(true_doc, (x, y))
        scene = pa.load(ROOT / "config" / "scenes" / "sim_default.yaml")
        tube = dict(scene["cylinders"][0]) if scene.get("cylinders") else {}
        tube.update({"x_m": round(lx, 6), "y_m": round(ly, 6), "radius_m": 0.015})
        scene["cylinders"] = [tube]
        scene["boxes"] = []
        path = work / f"grab_scene_{k}.yaml"
        pa.save(scene, path)
        s = Server(config, "--sim-arm", str(arm), "--scene", str(path))
        try:
            with ArmPlannerClient(s.address, timeout_s=60.0) as c:
                c.home()
                try:
                    events = list(c.grab(nearest=True, place_m=place))
                    why = events[-1].message if events else "no events"
                except ArmplanError as e:
                    events, why = [], str(e)
                t = pa.tube(c.sim_truth(events_after=2**63))
                placed = math.hypot(t.position.x_m - place[0], t.position.y_m - place[1])
                success = (bool(events) and events[-1].outcome == pb.GRAB_OUTCOME_SUCCEEDED
                           and not t.tipped and placed <= PLACE_TOLERANCE_M)
                ok += success
                print(f"  grab {k} ({pathlib.Path(config).name}): "
                      f"{'ok' if success else 'failed'}: {why}; placed {1e3 * placed:.0f} mm "
                      "from the place point", flush=True)
        finally:
            s.stop()
    return ok, trials


def main(argv):
    quick = "--quick" in argv
    out = next((a.split("=", 1)[1] for a in argv if a.startswith("--metrics_out=")), None)
    seeds = QUICK_SEEDS if quick else SEEDS
    trials = QUICK_GRABS if quick else GRABS_PER_CONFIG
    nominal = pa.load(conftest.CONFIG)
    rms, durations, errors, errors_nominal = [], [], [], []
    before = after = total = fitted = 0
    for seed in seeds:
        true_doc = pa.perturbed(nominal, seed=seed)
        truth = pa.true_parameters(true_doc)
        with tempfile.TemporaryDirectory(prefix="armplan_calib_bench_") as d:
            work = pathlib.Path(d)
            final, written = calibrate(true_doc, work)
            msg = final.message if final else "no final event"
            print(f"seed {seed}: {msg}", flush=True)
            b, n = campaign(conftest.CONFIG, true_doc, work, trials, seed)
            before += b
            total += n
            errors_nominal.append(group_errors(pa.true_parameters(nominal), truth))
            if written is None:
                print(f"seed {seed}: grabs {b}/{n} with the nominal config; no fit", flush=True)
                continue
            fitted += 1
            rms.append(final.held_out_rms_after_m)
            durations.append(final.duration_s)
            errors.append(group_errors(pa.true_parameters(pa.load(written)), truth))
            a, _ = campaign(written, true_doc, work, trials, seed)
            after += a
            print(f"seed {seed}: grabs {b}/{n} nominal, {a}/{n} calibrated; held-out RMS "
                  f"{1e3 * final.held_out_rms_after_m:.2f} mm; errors {errors[-1]}", flush=True)
    arms = f"{len(seeds)} perturbed arms (seeds {', '.join(map(str, seeds))})"
    metrics = {}

    def metric(name, value, unit, description):
        metrics[name] = {"value": value, "unit": unit, "description": description}

    metric("calib.auto.arms_fitted", fitted, "count", f"of {arms}, calibrate auto fitted")
    if rms:
        metric("calib.auto.residual_rms_m", max(rms), "m",
               f"held-out residual RMS with the fitted config, worst of {len(rms)} arms (4 "
               "held-out poses each; target <= 0.001)")
        metric("calib.auto.duration_s", sum(durations) / len(durations), "s",
               "calibrate auto's simulated duration (28 poses, 3 scans each), mean")
        for g in GROUPS:
            metric(f"calib.auto.param_error.{g}", max(e[g] for e in errors),
                   g.rsplit("_", 1)[1],
                   f"largest abs(fitted - true) in the group over the arms (nominal: "
                   f"{max(e[g] for e in errors_nominal):.4g})")
    metric("grab.perturbed.success_rate.before", before / total if total else 0.0, "ratio",
           f"{before}/{total} static grabs with the nominal config on the {arms}")
    if fitted:
        metric("grab.perturbed.success_rate.after", after / (fitted * trials), "ratio",
               f"{after}/{fitted * trials} static grabs with the written config (target >= 0.98)")
    for name, m in metrics.items():
        print(f"{name} = {m['value']:.6g} {m['unit']}  ({m['description']})")
    if out:
        with open(out, "w") as f:
            json.dump(metrics, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
