"""A small client library over the generated armplan.v1 stubs: one method per RPC, timeouts on
every call, errors as ArmplanError carrying the gRPC status name."""
from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any, Generic, ParamSpec, TypeVar

import grpc

from armplan._generated import health_pb2, health_pb2_grpc, pb, pb_grpc
from armplan._generated import reflection_pb2, reflection_pb2_grpc

# Message types in the annotations come from the generated .pyi files; the annotations are never
# evaluated (from __future__ import annotations), so they cost nothing at run time.
Xyz = Sequence[float]
Message = TypeVar("Message")
Params = ParamSpec("Params")
Result = TypeVar("Result")

MODELS = {"three": pb.IK_MODEL_THREE_VECTOR, "four": pb.IK_MODEL_FOUR_VECTOR}
OBJECTIVES = {"none": pb.IK_OBJECTIVE_UNSPECIFIED, "nearest-seed": pb.IK_OBJECTIVE_NEAREST_SEED,
              "max-margin": pb.IK_OBJECTIVE_MAX_LIMIT_MARGIN, "least-tilt": pb.IK_OBJECTIVE_LEAST_TILT}


def scan_from_json(doc: dict[str, Any]) -> pb.LaserScan:
    """A LaserScan message from the JSON scan format of docs/LIDAR.md: sensor_msgs/LaserScan keys
    (angle_min, angle_increment, range_min, range_max, ranges; optional angle_max,
    time_increment, scan_time), with or without the _rad/_m/_s suffixes; null ranges are NaN."""
    def get(key: str, suffix: str, default: float | None = None) -> Any:
        for k in (key + suffix, key):
            if k in doc:
                return doc[k]
        if default is None:
            raise ValueError(f"scan: expected the key '{key}' (or '{key}{suffix}'), got keys "
                             f"{sorted(doc)}")
        return default
    ranges = get("ranges", "_m")
    if not isinstance(ranges, list):
        raise ValueError(f"scan.ranges: expected a list of ranges in metres, got {type(ranges).__name__}")
    scan = pb.LaserScan(
        angle_min_rad=float(get("angle_min", "_rad")),
        angle_increment_rad=float(get("angle_increment", "_rad")),
        time_increment_s=float(get("time_increment", "_s", 0.0)),
        scan_time_s=float(get("scan_time", "_s", 0.0)),
        range_min_m=float(get("range_min", "_m")),
        range_max_m=float(get("range_max", "_m")),
        ranges_m=[float("nan") if r is None else float(r) for r in ranges])
    if "angle_max" in doc or "angle_max_rad" in doc:
        scan.angle_max_rad = float(get("angle_max", "_rad"))
    return scan


class ArmplanError(Exception):
    """A failed call: `code` is the gRPC status name (e.g. "OUT_OF_RANGE")."""

    def __init__(self, code: str, details: str | None) -> None:
        super().__init__(f"{code}: {details}")
        self.code = code
        self.details = details


def _wrap(fn: Callable[Params, Result]) -> Callable[Params, Result]:
    """A client method whose grpc.RpcError becomes ArmplanError (code name and details)."""
    @functools.wraps(fn)
    def call(*args: Params.args, **kwargs: Params.kwargs) -> Result:
        try:
            return fn(*args, **kwargs)
        except grpc.RpcError as e:
            raise ArmplanError(e.code().name, e.details()) from None
    return call


GRIP_ACTIONS = {"open": pb.GRIP_ACTION_OPEN, "close": pb.GRIP_ACTION_CLOSE,
                "measure": pb.GRIP_ACTION_MEASURE}
STOP_MODES = {"default": pb.STOP_MODE_UNSPECIFIED, "hold": pb.STOP_MODE_HOLD,
              "disable-torque": pb.STOP_MODE_DISABLE_TORQUE}


class _Stream(Generic[Message]):
    """A server stream: iterate it (a failure mid-stream raises ArmplanError too), or cancel()
    it (a cancelled Grab stops the arm)."""

    def __init__(self, call: Any) -> None:
        self._call = call  # a grpc call object: an iterator of Message with cancel()

    def __iter__(self) -> Iterator[Message]:
        try:
            yield from self._call
        except grpc.RpcError as e:
            if e.code() == grpc.StatusCode.CANCELLED and self._call.cancelled():
                return
            raise ArmplanError(e.code().name, e.details()) from None

    def cancel(self) -> None:
        self._call.cancel()


def _point(xyz: Xyz) -> pb.Point3:
    x, y, z = (float(v) for v in xyz)
    return pb.Point3(x_m=x, y_m=y, z_m=z)


class MotionMixin:
    """Grab, Place, Stop, Home and WatchState (docs/GRAB.md); mixed into ArmPlannerClient."""

    _rpc: pb_grpc.ArmPlannerStub
    timeout_s: float

    def grab(self, nearest: bool = True, point_m: Xyz | None = None, place_m: Xyz | None = None,
             max_grip_attempts: int | None = None,
             timeout_s: float = 600.0) -> _Stream[pb.GrabEvent]:
        """Yields GrabEvent messages as the server moves through the states; the last has
        final = True and the outcome. Refusals (OUT_OF_RANGE, FAILED_PRECONDITION, ...) raise
        ArmplanError before any event."""
        req = pb.GrabRequest()
        if point_m is not None:
            req.point.CopyFrom(_point(point_m))
        else:
            req.nearest = bool(nearest)
        if place_m is not None:
            req.place.CopyFrom(_point(place_m))
        if max_grip_attempts is not None:
            req.options.max_grip_attempts = int(max_grip_attempts)
        return _Stream(self._rpc.Grab(req, timeout=timeout_s))

    @_wrap
    def place(self, place_m: Xyz) -> pb.PlaceResponse:
        return self._rpc.Place(pb.PlaceRequest(place=_point(place_m)), timeout=self.timeout_s)

    @_wrap
    def stop(self, mode: str = "default") -> pb.StopResponse:
        if mode not in STOP_MODES:
            raise ValueError(f"mode: expected one of {sorted(STOP_MODES)}, got {mode!r}")
        return self._rpc.Stop(pb.StopRequest(mode=STOP_MODES[mode]), timeout=self.timeout_s)

    @_wrap
    def home(self, timeout_s: float = 120.0) -> pb.HomeResponse:
        return self._rpc.Home(pb.HomeRequest(), timeout=timeout_s)

    def watch(self, rate_hz: float = 10.0,
              timeout_s: float | None = None) -> _Stream[pb.ArmState]:
        """Yields ArmState messages at rate_hz until the caller stops iterating."""
        return _Stream(self._rpc.WatchState(pb.WatchStateRequest(rate_hz=rate_hz),
                                             timeout=timeout_s))

    def grip(self, action: str, load_threshold: int | None = None,
             jaw_opening_m: float | None = None, timeout_s: float = 60.0) -> _Stream[pb.GripEvent]:
        """The gripper alone (docs/GRAB.md "Tuning the grip"): action "open", "close" or
        "measure". Yields GripEvent messages, a sample per control cycle, the last one the
        result. Refusals (FAILED_PRECONDITION while a grab runs, ...) raise ArmplanError."""
        if action not in GRIP_ACTIONS:
            raise ValueError(f"action: expected one of {sorted(GRIP_ACTIONS)}, got {action!r}")
        req = pb.GripRequest(action=GRIP_ACTIONS[action])
        if load_threshold is not None:
            req.load_threshold = int(load_threshold)
        if jaw_opening_m is not None:
            req.jaw_opening_m = float(jaw_opening_m)
        return _Stream(self._rpc.Grip(req, timeout=timeout_s))

    def grip_run(self, action: str, **kwargs: Any) -> tuple[list[pb.GripSample], pb.GripResult]:
        """grip() to its end: the samples and the result."""
        samples, result = [], None
        for e in self.grip(action, **kwargs):
            if e.HasField("sample"):
                samples.append(e.sample)
            else:
                result = e.result
        if result is None:
            raise ArmplanError("UNKNOWN", "the grip stream ended without a result")
        return samples, result

    @_wrap
    def suggest_grip_threshold(self, air_peak_loads: Iterable[int],
                               object_contact_loads: Iterable[int]
                               ) -> pb.SuggestGripThresholdResponse:
        return self._rpc.SuggestGripThreshold(
            pb.SuggestGripThresholdRequest(air_peak_loads=[int(v) for v in air_peak_loads],
                                           object_contact_loads=[int(v) for v in object_contact_loads]),
            timeout=self.timeout_s)
    # Moves (docs/API.md "Moving the arm"): each yields MoveEvent messages (ACCEPTED with the
    # trajectory, MOVING every control cycle, the last DONE with final = True and the outcome);
    # a refusal raises ArmplanError before any event, with nothing moved.
    def move_to_joints(self, joints_rad: Iterable[float], jaw_opening_m: float | None = None,
                       scene: pb.Scene | None = None,
                       timeout_s: float = 300.0) -> _Stream[pb.MoveEvent]:
        req = pb.MoveToJointsRequest(joints_rad=[float(q) for q in joints_rad])
        if jaw_opening_m is not None:
            req.jaw_opening_m = float(jaw_opening_m)
        if scene is not None:
            req.scene.CopyFrom(scene)
        return _Stream(self._rpc.MoveToJoints(req, timeout=timeout_s))

    def move_to_point(self, target_m: Xyz, max_tilt_rad: float | None = None,
                      jaw_opening_m: float | None = None, wrist_roll_rad: float | None = None,
                      allow_back: bool = False, scene: pb.Scene | None = None,
                      timeout_s: float = 300.0) -> _Stream[pb.MoveEvent]:
        """The gripper centre to target_m, level (max_tilt_rad None) or within the tilt bound."""
        req = pb.MoveToPointRequest(target=_point(target_m), allow_back=bool(allow_back))
        if max_tilt_rad is not None:
            req.max_tilt_rad = float(max_tilt_rad)
        if jaw_opening_m is not None:
            req.jaw_opening_m = float(jaw_opening_m)
        if wrist_roll_rad is not None:
            req.wrist_roll_rad = float(wrist_roll_rad)
        if scene is not None:
            req.scene.CopyFrom(scene)
        return _Stream(self._rpc.MoveToPoint(req, timeout=timeout_s))

    def execute_trajectory(self, trajectory: pb.JointTrajectory,
                           jaw_opening_m: float | None = None, scene: pb.Scene | None = None,
                           timeout_s: float = 600.0) -> _Stream[pb.MoveEvent]:
        req = pb.ExecuteTrajectoryRequest(trajectory=trajectory)
        if jaw_opening_m is not None:
            req.jaw_opening_m = float(jaw_opening_m)
        if scene is not None:
            req.scene.CopyFrom(scene)
        return _Stream(self._rpc.ExecuteTrajectory(req, timeout=timeout_s))

    def move_and_wait(self, stream: _Stream[pb.MoveEvent],
                      on_event: Callable[[pb.MoveEvent], None] | None = None) -> pb.MoveEvent:
        """Drains a move's stream; returns its final event."""
        final = None
        for e in stream:
            if on_event is not None:
                on_event(e)
            if e.final:
                final = e
        if final is None:
            raise ArmplanError("UNKNOWN", "the move's stream ended without a final event")
        return final


SIM_FAULTS = {"disconnect": pb.SIM_FAULT_KIND_SERVO_DISCONNECT, "reconnect": pb.SIM_FAULT_KIND_SERVO_RECONNECT,
              "drop-replies": pb.SIM_FAULT_KIND_SERVO_DROP_REPLIES,
              "corrupt-checksums": pb.SIM_FAULT_KIND_SERVO_CORRUPT_CHECKSUMS, "alarm": pb.SIM_FAULT_KIND_SERVO_ALARM,
              "lidar-disconnect": pb.SIM_FAULT_KIND_LIDAR_DISCONNECT, "lidar-reconnect": pb.SIM_FAULT_KIND_LIDAR_RECONNECT,
              "lidar-garble": pb.SIM_FAULT_KIND_LIDAR_GARBLE}


class SimMixin:
    """The twin's ground truth and fault injection (armplan-server --sim only; elsewhere they
    raise ArmplanError FAILED_PRECONDITION)."""

    _rpc: pb_grpc.ArmPlannerStub
    timeout_s: float

    @_wrap
    def sim_truth(self, events_after: int = 0) -> pb.SimTruth:
        """SimTruth: simulated time, joints, objects (arm base frame) and events with seq >
        events_after; pass last_seq back as the next cursor."""
        return self._rpc.GetSimTruth(pb.GetSimTruthRequest(events_after=int(events_after)),
                                      timeout=self.timeout_s)

    @_wrap
    def inject_sim_fault(self, kind: str, servo_id: int = 0, count: int = 1,
                         alarm_bits: int = 0) -> pb.InjectSimFaultResponse:
        """kind: a key of SIM_FAULTS; servo_id for the servo kinds; count for drop-replies,
        corrupt-checksums and lidar-garble; alarm_bits for alarm (0x04 overheating, 0x20
        overload, 0 clears)."""
        if kind not in SIM_FAULTS:
            raise ValueError(f"kind: expected one of {sorted(SIM_FAULTS)}, got {kind!r}")
        return self._rpc.InjectSimFault(
            pb.InjectSimFaultRequest(kind=SIM_FAULTS[kind], servo_id=int(servo_id),
                                     count=int(count), alarm_bits=int(alarm_bits)),
            timeout=self.timeout_s)

    @_wrap
    def record(self, action: str, path: str = "") -> pb.RecordResponse:
        """The flight recorder (docs/VIEW.md): action "start" (path: a new .mcap file on the
        server), "stop" or "status"."""
        actions = {"start": pb.RECORD_ACTION_START, "stop": pb.RECORD_ACTION_STOP,
                   "status": pb.RECORD_ACTION_STATUS}
        if action not in actions:
            raise ValueError(f"action: expected one of {sorted(actions)}, got {action!r}")
        return self._rpc.Record(pb.RecordRequest(action=actions[action], path=path),
                                timeout=self.timeout_s)


class _BearerToken(grpc.UnaryUnaryClientInterceptor, grpc.UnaryStreamClientInterceptor,
                   grpc.StreamUnaryClientInterceptor, grpc.StreamStreamClientInterceptor):
    """Adds "authorization: Bearer <token>" to every call (also over plaintext loopback, where
    gRPC's call credentials are not allowed)."""

    def __init__(self, token: str) -> None:
        self._metadata = ("authorization", "Bearer " + token)

    def _details(self, details: grpc.ClientCallDetails) -> _CallDetails:
        metadata = (*(details.metadata or ()), self._metadata)
        return _CallDetails(details.method, details.timeout, metadata, details.credentials,
                            getattr(details, "wait_for_ready", None),
                            getattr(details, "compression", None))

    def intercept_unary_unary(self, continuation: Callable[..., Any],
                              details: grpc.ClientCallDetails, request: Any) -> Any:
        return continuation(self._details(details), request)

    def intercept_unary_stream(self, continuation: Callable[..., Any],
                               details: grpc.ClientCallDetails, request: Any) -> Any:
        return continuation(self._details(details), request)

    def intercept_stream_unary(self, continuation: Callable[..., Any],
                               details: grpc.ClientCallDetails, request_iterator: Any) -> Any:
        return continuation(self._details(details), request_iterator)

    def intercept_stream_stream(self, continuation: Callable[..., Any],
                                details: grpc.ClientCallDetails, request_iterator: Any) -> Any:
        return continuation(self._details(details), request_iterator)


class _CallDetails(grpc.ClientCallDetails):
    def __init__(self, method: str, timeout: float | None,
                 metadata: tuple[tuple[str, str | bytes], ...],
                 credentials: grpc.CallCredentials | None, wait_for_ready: bool | None,
                 compression: grpc.Compression | None) -> None:
        self.method = method
        self.timeout = timeout
        self.metadata = metadata
        self.credentials = credentials
        self.wait_for_ready = wait_for_ready
        self.compression = compression


def read_token_file(path: str) -> str:
    """The token in a file, without its trailing newline."""
    with open(path, encoding="ascii") as f:
        return f.read().rstrip()


class ArmPlannerClient(MotionMixin, SimMixin):
    """Connection to one armplan-server. timeout_s bounds every call.

    token: bearer token sent with every call (the server's --auth-token-file).
    tls_ca: PEM file of the CA that signed the server's certificate; TLS instead of plaintext.
    tls_cert, tls_key: this client's certificate and key, for servers that require them.
    tls_server_name: the name to check the server certificate against, when it is not the
    address's host (e.g. "localhost" when dialling 127.0.0.1)."""

    def __init__(self, address: str = "127.0.0.1:50051", timeout_s: float = 5.0,
                 token: str | None = None, tls_ca: str | None = None, tls_cert: str | None = None,
                 tls_key: str | None = None, tls_server_name: str | None = None) -> None:
        if not (timeout_s > 0 and math.isfinite(timeout_s)):
            raise ValueError(f"timeout_s: expected a positive number of seconds, got {timeout_s}")
        if (tls_cert is None) != (tls_key is None):
            raise ValueError("tls_cert, tls_key: expected both or neither")
        if tls_cert is not None and tls_ca is None:
            raise ValueError("tls_cert: expected tls_ca too (client certificates need TLS)")
        self.address = address
        self.timeout_s = timeout_s
        # Packed IK answers for 100k targets reach ~16 MB; gRPC's default limit is 4 MB.
        options: list[tuple[str, Any]] = [("grpc.max_receive_message_length", 64 << 20)]
        self._channel: grpc.Channel
        if tls_ca is None:
            self._channel = grpc.insecure_channel(address, options=options)
        else:
            def read(path: str) -> bytes:
                with open(path, "rb") as f:
                    return f.read()
            creds = grpc.ssl_channel_credentials(
                root_certificates=read(tls_ca),
                private_key=read(tls_key) if tls_key else None,
                certificate_chain=read(tls_cert) if tls_cert else None)
            if tls_server_name:
                options.append(("grpc.ssl_target_name_override", tls_server_name))
            self._channel = grpc.secure_channel(address, creds, options=options)
        if token is not None:
            self._channel = grpc.intercept_channel(self._channel, _BearerToken(token))
        self._rpc = pb_grpc.ArmPlannerStub(self._channel)

    def close(self) -> None:
        self._channel.close()

    def __enter__(self) -> ArmPlannerClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @_wrap
    def health(self, service: str = "") -> str:
        """Serving status name of the whole server (or one service): "SERVING", ..."""
        stub = health_pb2_grpc.HealthStub(self._channel)
        res = stub.Check(health_pb2.HealthCheckRequest(service=service), timeout=self.timeout_s)
        return health_pb2.HealthCheckResponse.ServingStatus.Name(res.status)

    @_wrap
    def services(self) -> list[str]:
        """Service names the server lists through reflection."""
        stub = reflection_pb2_grpc.ServerReflectionStub(self._channel)
        req = reflection_pb2.ServerReflectionRequest(list_services="")
        for res in stub.ServerReflectionInfo(iter([req]), timeout=self.timeout_s):
            return sorted(s.name for s in res.list_services_response.service)
        return []

    @_wrap
    def model(self) -> pb.ArmModel:
        return self._rpc.GetArmModel(pb.GetArmModelRequest(), timeout=self.timeout_s)

    @_wrap
    def robot_description(self) -> pb.RobotDescription:
        """The arm's URDF and the joint names of every joints_rad vector (docs/VIEW.md)."""
        return self._rpc.GetRobotDescription(pb.GetRobotDescriptionRequest(),
                                             timeout=self.timeout_s)

    @_wrap
    def view_stats(self) -> pb.ViewStats:
        """The telemetry stream's consumers and what each lost to a full queue (docs/VIEW.md)."""
        return self._rpc.GetViewStats(pb.GetViewStatsRequest(), timeout=self.timeout_s)

    @_wrap
    def fk(self, joints_rad: Iterable[float],
           jaw_opening_m: float | None = None) -> pb.ComputeFkResponse:
        req = pb.ComputeFkRequest(joints_rad=list(joints_rad))
        if jaw_opening_m is not None:
            req.jaw_opening_m = jaw_opening_m
        return self._rpc.ComputeFk(req, timeout=self.timeout_s)

    @staticmethod
    def ik_request(x_m: float, y_m: float, z_m: float = 0.0, model: str = "four",
                   jaw_opening_m: float | None = None, target_width_m: float | None = None,
                   height_window_m: tuple[float, float] | None = None,
                   wrist_roll_rad: float = 0.0, front_only: bool = False,
                   omit_servo_ticks: bool = False,
                   refinement: dict[str, Any] | None = None) -> pb.ComputeIkRequest:
        """refinement: a dict of IkRefinementOptions fields, e.g. {"exact_height": True,
        "objective": "least-tilt", "allow_approximate": True, "max_deviation_m": 0.05}."""
        if model not in MODELS:
            raise ValueError(f"model: expected one of {sorted(MODELS)}, got {model!r}")
        req = pb.ComputeIkRequest(model=MODELS[model], wrist_roll_rad=wrist_roll_rad,
                                  front_only=front_only, omit_servo_ticks=omit_servo_ticks)
        for key, value in (refinement or {}).items():
            if key == "objective":
                if value not in OBJECTIVES:
                    raise ValueError(f"objective: expected one of {sorted(OBJECTIVES)}, got {value!r}")
                req.refinement.objective = OBJECTIVES[value]
            elif key == "seed_joints_rad":
                req.refinement.seed_joints_rad.extend(value)
            else:
                setattr(req.refinement, key, value)
        req.target.x_m, req.target.y_m, req.target.z_m = x_m, y_m, z_m
        if jaw_opening_m is not None:
            req.jaw_opening_m = jaw_opening_m
        if target_width_m is not None:
            req.target_width_m = target_width_m
        if height_window_m is not None:
            req.height_window.min_height_m, req.height_window.max_height_m = height_window_m
        return req

    @_wrap
    def ik(self, x_m: float, y_m: float, z_m: float = 0.0,
           **options: Any) -> pb.ComputeIkResponse:
        """Analytic IK; raises ArmplanError("OUT_OF_RANGE", why) for an unreachable target."""
        return self._rpc.ComputeIk(self.ik_request(x_m, y_m, z_m, **options),
                                    timeout=self.timeout_s)

    @_wrap
    def ik_batch(self, requests: Iterable[pb.ComputeIkRequest]) -> pb.ComputeIkBatchResponse:
        return self._rpc.ComputeIkBatch(pb.ComputeIkBatchRequest(requests=requests),
                                         timeout=self.timeout_s)

    @_wrap
    def ik_packed(self, targets_m: Iterable[Xyz], **options: Any
                  ) -> list[tuple[str, list[tuple[str, list[float], float]]]]:
        """Many targets [(x, y, z), ...] with one set of options (see ik_request).

        Returns a list with, per target, (status name, [(branch name, joints_rad, z_m), ...]).
        """
        req = pb.ComputeIkPackedRequest(options=self.ik_request(0.0, 0.0, 0.0, **options))
        for t in targets_m:
            if len(t) != 3:
                raise ValueError(f"targets_m: expected (x, y, z) per target, got {t!r}")
            req.targets_m.extend(t)
        res = self._rpc.ComputeIkPacked(req, timeout=self.timeout_s)
        out: list[tuple[str, list[tuple[str, list[float], float]]]] = []
        k = 0
        for status, count in zip(res.status, res.solution_count):
            sols: list[tuple[str, list[float], float]] = []
            for j in range(k, k + count):
                sols.append((pb.IkBranch.Name(res.branch[j]), list(res.joints_rad[4 * j:4 * j + 4]),
                             res.gripper_center_z_m[j]))
            k += count
            out.append((pb.IkStatus.Name(status), sols))
        return out

    @_wrap
    def calibrate_auto(self, poses: int = 0, held_out_poses: int | None = None,
                       scans_per_pose: int = 0, max_tilt_rad: float | None = None,
                       keep_holding: bool = False, timeout_s: float = 1800.0,
                       **tube: float) -> _Stream[pb.CalibrateAutoEvent]:
        """Self-calibration (docs/CALIBRATION.md "calibrate auto"): the jaws around a tall tube,
        the server grips it, moves it through its pose set and fits. Yields CalibrateAutoEvent
        messages (GRIPPED, POSE_SET, SAMPLE or SKIPPED per pose, the last DONE with final = True
        and the report); refusals raise ArmplanError before anything moves. tube: tube_below_m,
        tube_above_m, tube_radius_m."""
        req = pb.CalibrateAutoRequest(poses=int(poses), scans_per_pose=int(scans_per_pose),
                                      keep_holding=bool(keep_holding))
        if held_out_poses is not None:
            req.held_out_poses = int(held_out_poses)
        if max_tilt_rad is not None:
            req.max_tilt_rad = float(max_tilt_rad)
        for key, value in tube.items():
            if key not in ("tube_below_m", "tube_above_m", "tube_radius_m"):
                raise ValueError(f"{key}: expected tube_below_m, tube_above_m or tube_radius_m")
            setattr(req, key, float(value))
        return _Stream(self._rpc.CalibrateAuto(req, timeout=timeout_s))

    @_wrap
    def calibrate(self, samples_csv: str, **options: Any) -> pb.CalibrateResponse:
        """Fits the arm model to CSV samples (docs/CALIBRATION.md); options are CalibrateRequest
        fields (hold_link_lengths, fit_palm_reach, hold_joint_offsets, ...)."""
        req = pb.CalibrateRequest(samples_csv=samples_csv, **options)
        return self._rpc.Calibrate(req, timeout=self.timeout_s)

    @_wrap
    def detect(self, scan: pb.LaserScan | None = None,
               method: str = "fit", fuse_scans: int = 0) -> pb.DetectTargetsResponse:
        """Targets in a LaserScan message (see scan_from_json), or in a scan the server grabs
        from its live sensor when scan is None; method "fit" (ours) or "seed". fuse_scans > 1
        (live only): that many scans fused through the server's tracker (fused_* fields)."""
        methods = {"fit": pb.DETECTION_METHOD_FIT, "seed": pb.DETECTION_METHOD_SEED}
        if method not in methods:
            raise ValueError(f"method: expected one of {sorted(methods)}, got {method!r}")
        req = pb.DetectTargetsRequest(method=methods[method], fuse_scans=fuse_scans)
        if scan is not None:
            req.scan.CopyFrom(scan)
        return self._rpc.DetectTargets(req, timeout=self.timeout_s)

    @staticmethod
    def scene(cylinders: Iterable[dict[str, Any]] = (), boxes: Iterable[dict[str, Any]] = (),
              held_object: dict[str, Any] | None = None) -> pb.Scene:
        """A Scene message from dicts: cylinders {name, x_m, y_m, z_min_m, z_max_m, radius_m,
        padding_m}, boxes {name, center (x, y, z), size_m (x, y, z), yaw_rad, padding_m}."""
        sc = pb.Scene()
        for c in cylinders:
            sc.cylinders.add(**c)
        for b in boxes:
            b = dict(b)
            cx, cy, cz = b.pop("center")
            sx, sy, sz = b.pop("size_m")
            sc.boxes.add(center=pb.Point3(x_m=cx, y_m=cy, z_m=cz), size_x_m=sx, size_y_m=sy,
                         size_z_m=sz, **b)
        if held_object:
            sc.held_object.CopyFrom(pb.HeldObject(**held_object))
        return sc

    @_wrap
    def plan(self, start_joints_rad: Iterable[float], joints_rad: Iterable[float] | None = None,
             position_m: Xyz | None = None, level_grasp_xy_m: Sequence[float] | None = None,
             scene: pb.Scene | None = None, approach_distance_m: float | None = None,
             **options: Any) -> pb.MotionPlanResponse:
        """PlanMotion to one goal: joints_rad, position_m (x, y, z) or level_grasp_xy_m (x, y).
        options are MotionPlanRequest fields (planner_id, seed, time_budget_s, ...)."""
        req = pb.MotionPlanRequest(start_joints_rad=list(start_joints_rad), **options)
        if joints_rad is not None:
            req.goal.joints.joints_rad.extend(joints_rad)
        elif position_m is not None:
            req.goal.position.x_m, req.goal.position.y_m, req.goal.position.z_m = position_m
        elif level_grasp_xy_m is not None:
            req.goal.level_grasp.x_m, req.goal.level_grasp.y_m = level_grasp_xy_m
            if approach_distance_m is not None:
                req.goal.level_grasp.approach_distance_m = approach_distance_m
        if scene is not None:
            req.scene.CopyFrom(scene)
        return self._rpc.PlanMotion(req, timeout=self.timeout_s)

    @_wrap
    def check_state(self, joints_rad: Iterable[float], scene: pb.Scene | None = None,
                    jaw_opening_m: float | None = None) -> pb.CheckStateResponse:
        req = pb.CheckStateRequest(joints_rad=list(joints_rad))
        if jaw_opening_m is not None:
            req.jaw_opening_m = jaw_opening_m
        if scene is not None:
            req.scene.CopyFrom(scene)
        return self._rpc.CheckState(req, timeout=self.timeout_s)

