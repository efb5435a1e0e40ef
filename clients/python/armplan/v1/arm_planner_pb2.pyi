from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from typing import ClassVar as _ClassVar, Iterable as _Iterable, Mapping as _Mapping, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor
DETECTION_METHOD_FIT: DetectionMethod
DETECTION_METHOD_SEED: DetectionMethod
DETECTION_METHOD_UNSPECIFIED: DetectionMethod
GRAB_OUTCOME_ABORTED: GrabOutcome
GRAB_OUTCOME_FAULTED: GrabOutcome
GRAB_OUTCOME_MISSED: GrabOutcome
GRAB_OUTCOME_STOPPED: GrabOutcome
GRAB_OUTCOME_SUCCEEDED: GrabOutcome
GRAB_OUTCOME_UNSPECIFIED: GrabOutcome
GRAB_STATE_APPROACH: GrabState
GRAB_STATE_FAULT: GrabState
GRAB_STATE_GRIP: GrabState
GRAB_STATE_LIFT: GrabState
GRAB_STATE_NEUTRAL: GrabState
GRAB_STATE_PLACE: GrabState
GRAB_STATE_RELEASE: GrabState
GRAB_STATE_UNSPECIFIED: GrabState
IK_BRANCH_BACK_ELBOW_DOWN: IkBranch
IK_BRANCH_BACK_ELBOW_UP: IkBranch
IK_BRANCH_FRONT_ELBOW_DOWN: IkBranch
IK_BRANCH_FRONT_ELBOW_UP: IkBranch
IK_BRANCH_UNSPECIFIED: IkBranch
IK_MODEL_FOUR_VECTOR: IkModel
IK_MODEL_THREE_VECTOR: IkModel
IK_MODEL_UNSPECIFIED: IkModel
IK_OBJECTIVE_LEAST_TILT: IkObjective
IK_OBJECTIVE_MAX_LIMIT_MARGIN: IkObjective
IK_OBJECTIVE_NEAREST_SEED: IkObjective
IK_OBJECTIVE_UNSPECIFIED: IkObjective
IK_PATH_ANALYTIC: IkPath
IK_PATH_APPROXIMATE: IkPath
IK_PATH_REFINED: IkPath
IK_PATH_UNSPECIFIED: IkPath
IK_STATUS_INVALID_INPUT: IkStatus
IK_STATUS_JAW_OUT_OF_RANGE: IkStatus
IK_STATUS_JOINT_LIMITS: IkStatus
IK_STATUS_OUTSIDE_HEIGHT_WINDOW: IkStatus
IK_STATUS_SOLVED: IkStatus
IK_STATUS_TIMEOUT: IkStatus
IK_STATUS_TOO_CLOSE: IkStatus
IK_STATUS_TOO_FAR: IkStatus
IK_STATUS_UNREACHABLE: IkStatus
IK_STATUS_UNSPECIFIED: IkStatus
PLAN_CODE_GOAL_IN_COLLISION: PlanCode
PLAN_CODE_INVALID_GOAL: PlanCode
PLAN_CODE_INVALID_REQUEST: PlanCode
PLAN_CODE_NO_IK_SOLUTION: PlanCode
PLAN_CODE_PLANNING_FAILED: PlanCode
PLAN_CODE_START_STATE_IN_COLLISION: PlanCode
PLAN_CODE_SUCCESS: PlanCode
PLAN_CODE_TIMED_OUT: PlanCode
PLAN_CODE_UNSPECIFIED: PlanCode
SAMPLE_FRAME_ARM_BASE: SampleFrame
SAMPLE_FRAME_LIDAR: SampleFrame
SAMPLE_FRAME_UNSPECIFIED: SampleFrame
SIM_FAULT_KIND_LIDAR_DISCONNECT: SimFaultKind
SIM_FAULT_KIND_LIDAR_GARBLE: SimFaultKind
SIM_FAULT_KIND_LIDAR_RECONNECT: SimFaultKind
SIM_FAULT_KIND_SERVO_ALARM: SimFaultKind
SIM_FAULT_KIND_SERVO_CORRUPT_CHECKSUMS: SimFaultKind
SIM_FAULT_KIND_SERVO_DISCONNECT: SimFaultKind
SIM_FAULT_KIND_SERVO_DROP_REPLIES: SimFaultKind
SIM_FAULT_KIND_SERVO_RECONNECT: SimFaultKind
SIM_FAULT_KIND_UNSPECIFIED: SimFaultKind
STOP_MODE_DISABLE_TORQUE: StopMode
STOP_MODE_HOLD: StopMode
STOP_MODE_UNSPECIFIED: StopMode

class ArmModel(_message.Message):
    __slots__ = ["finger_length_m", "forearm_m", "joints", "lidar_mount", "max_jaw_opening_m", "max_reach_from_shoulder_m", "min_jaw_opening_m", "name", "palm_reach_m", "pivot_offset_m", "servo_center_ticks", "servo_max_ticks", "servo_min_ticks", "servo_model", "servo_range_rad", "shoulder_elevation_rad", "shoulder_offset_m", "upper_arm_m"]
    FINGER_LENGTH_M_FIELD_NUMBER: _ClassVar[int]
    FOREARM_M_FIELD_NUMBER: _ClassVar[int]
    JOINTS_FIELD_NUMBER: _ClassVar[int]
    LIDAR_MOUNT_FIELD_NUMBER: _ClassVar[int]
    MAX_JAW_OPENING_M_FIELD_NUMBER: _ClassVar[int]
    MAX_REACH_FROM_SHOULDER_M_FIELD_NUMBER: _ClassVar[int]
    MIN_JAW_OPENING_M_FIELD_NUMBER: _ClassVar[int]
    NAME_FIELD_NUMBER: _ClassVar[int]
    PALM_REACH_M_FIELD_NUMBER: _ClassVar[int]
    PIVOT_OFFSET_M_FIELD_NUMBER: _ClassVar[int]
    SERVO_CENTER_TICKS_FIELD_NUMBER: _ClassVar[int]
    SERVO_MAX_TICKS_FIELD_NUMBER: _ClassVar[int]
    SERVO_MIN_TICKS_FIELD_NUMBER: _ClassVar[int]
    SERVO_MODEL_FIELD_NUMBER: _ClassVar[int]
    SERVO_RANGE_RAD_FIELD_NUMBER: _ClassVar[int]
    SHOULDER_ELEVATION_RAD_FIELD_NUMBER: _ClassVar[int]
    SHOULDER_OFFSET_M_FIELD_NUMBER: _ClassVar[int]
    UPPER_ARM_M_FIELD_NUMBER: _ClassVar[int]
    finger_length_m: float
    forearm_m: float
    joints: _containers.RepeatedCompositeFieldContainer[JointInfo]
    lidar_mount: Pose
    max_jaw_opening_m: float
    max_reach_from_shoulder_m: float
    min_jaw_opening_m: float
    name: str
    palm_reach_m: float
    pivot_offset_m: float
    servo_center_ticks: int
    servo_max_ticks: int
    servo_min_ticks: int
    servo_model: str
    servo_range_rad: float
    shoulder_elevation_rad: float
    shoulder_offset_m: float
    upper_arm_m: float
    def __init__(self, name: _Optional[str] = ..., shoulder_offset_m: _Optional[float] = ..., shoulder_elevation_rad: _Optional[float] = ..., upper_arm_m: _Optional[float] = ..., forearm_m: _Optional[float] = ..., palm_reach_m: _Optional[float] = ..., finger_length_m: _Optional[float] = ..., pivot_offset_m: _Optional[float] = ..., min_jaw_opening_m: _Optional[float] = ..., max_jaw_opening_m: _Optional[float] = ..., joints: _Optional[_Iterable[_Union[JointInfo, _Mapping]]] = ..., servo_model: _Optional[str] = ..., servo_min_ticks: _Optional[int] = ..., servo_max_ticks: _Optional[int] = ..., servo_center_ticks: _Optional[int] = ..., servo_range_rad: _Optional[float] = ..., lidar_mount: _Optional[_Union[Pose, _Mapping]] = ..., max_reach_from_shoulder_m: _Optional[float] = ...) -> None: ...

class ArmState(_message.Message):
    __slots__ = ["busy", "fault_reason", "feedback_error", "homed", "joints_rad", "servos", "state", "target", "time_s"]
    BUSY_FIELD_NUMBER: _ClassVar[int]
    FAULT_REASON_FIELD_NUMBER: _ClassVar[int]
    FEEDBACK_ERROR_FIELD_NUMBER: _ClassVar[int]
    HOMED_FIELD_NUMBER: _ClassVar[int]
    JOINTS_RAD_FIELD_NUMBER: _ClassVar[int]
    SERVOS_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    TARGET_FIELD_NUMBER: _ClassVar[int]
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    busy: bool
    fault_reason: str
    feedback_error: str
    homed: bool
    joints_rad: _containers.RepeatedScalarFieldContainer[float]
    servos: _containers.RepeatedCompositeFieldContainer[ServoStatus]
    state: GrabState
    target: Point3
    time_s: float
    def __init__(self, state: _Optional[_Union[GrabState, str]] = ..., busy: bool = ..., homed: bool = ..., target: _Optional[_Union[Point3, _Mapping]] = ..., joints_rad: _Optional[_Iterable[float]] = ..., servos: _Optional[_Iterable[_Union[ServoStatus, _Mapping]]] = ..., fault_reason: _Optional[str] = ..., feedback_error: _Optional[str] = ..., time_s: _Optional[float] = ...) -> None: ...

class BoxObstacle(_message.Message):
    __slots__ = ["center", "name", "padding_m", "size_x_m", "size_y_m", "size_z_m", "yaw_rad"]
    CENTER_FIELD_NUMBER: _ClassVar[int]
    NAME_FIELD_NUMBER: _ClassVar[int]
    PADDING_M_FIELD_NUMBER: _ClassVar[int]
    SIZE_X_M_FIELD_NUMBER: _ClassVar[int]
    SIZE_Y_M_FIELD_NUMBER: _ClassVar[int]
    SIZE_Z_M_FIELD_NUMBER: _ClassVar[int]
    YAW_RAD_FIELD_NUMBER: _ClassVar[int]
    center: Point3
    name: str
    padding_m: float
    size_x_m: float
    size_y_m: float
    size_z_m: float
    yaw_rad: float
    def __init__(self, name: _Optional[str] = ..., center: _Optional[_Union[Point3, _Mapping]] = ..., size_x_m: _Optional[float] = ..., size_y_m: _Optional[float] = ..., size_z_m: _Optional[float] = ..., yaw_rad: _Optional[float] = ..., padding_m: _Optional[float] = ...) -> None: ...

class CalibrateRequest(_message.Message):
    __slots__ = ["fit_palm_reach", "hold_joint_offsets", "hold_lidar_mount", "hold_link_lengths", "hold_shoulder_elevation", "max_condition_number", "samples", "samples_csv"]
    FIT_PALM_REACH_FIELD_NUMBER: _ClassVar[int]
    HOLD_JOINT_OFFSETS_FIELD_NUMBER: _ClassVar[int]
    HOLD_LIDAR_MOUNT_FIELD_NUMBER: _ClassVar[int]
    HOLD_LINK_LENGTHS_FIELD_NUMBER: _ClassVar[int]
    HOLD_SHOULDER_ELEVATION_FIELD_NUMBER: _ClassVar[int]
    MAX_CONDITION_NUMBER_FIELD_NUMBER: _ClassVar[int]
    SAMPLES_CSV_FIELD_NUMBER: _ClassVar[int]
    SAMPLES_FIELD_NUMBER: _ClassVar[int]
    fit_palm_reach: bool
    hold_joint_offsets: bool
    hold_lidar_mount: bool
    hold_link_lengths: bool
    hold_shoulder_elevation: bool
    max_condition_number: float
    samples: _containers.RepeatedCompositeFieldContainer[CalibrationSample]
    samples_csv: str
    def __init__(self, samples: _Optional[_Iterable[_Union[CalibrationSample, _Mapping]]] = ..., samples_csv: _Optional[str] = ..., hold_link_lengths: bool = ..., fit_palm_reach: bool = ..., hold_shoulder_elevation: bool = ..., hold_joint_offsets: bool = ..., hold_lidar_mount: bool = ..., max_condition_number: _Optional[float] = ...) -> None: ...

class CalibrateResponse(_message.Message):
    __slots__ = ["calibrated_config_yaml", "condition_number", "max_after_m", "new_zero_offset_ticks", "num_samples", "parameters", "rms_after_m", "rms_after_rounding_m", "rms_before_m", "summary"]
    CALIBRATED_CONFIG_YAML_FIELD_NUMBER: _ClassVar[int]
    CONDITION_NUMBER_FIELD_NUMBER: _ClassVar[int]
    MAX_AFTER_M_FIELD_NUMBER: _ClassVar[int]
    NEW_ZERO_OFFSET_TICKS_FIELD_NUMBER: _ClassVar[int]
    NUM_SAMPLES_FIELD_NUMBER: _ClassVar[int]
    PARAMETERS_FIELD_NUMBER: _ClassVar[int]
    RMS_AFTER_M_FIELD_NUMBER: _ClassVar[int]
    RMS_AFTER_ROUNDING_M_FIELD_NUMBER: _ClassVar[int]
    RMS_BEFORE_M_FIELD_NUMBER: _ClassVar[int]
    SUMMARY_FIELD_NUMBER: _ClassVar[int]
    calibrated_config_yaml: str
    condition_number: float
    max_after_m: float
    new_zero_offset_ticks: _containers.RepeatedCompositeFieldContainer[ServoTicks]
    num_samples: int
    parameters: _containers.RepeatedCompositeFieldContainer[CalibrationEstimate]
    rms_after_m: float
    rms_after_rounding_m: float
    rms_before_m: float
    summary: str
    def __init__(self, parameters: _Optional[_Iterable[_Union[CalibrationEstimate, _Mapping]]] = ..., new_zero_offset_ticks: _Optional[_Iterable[_Union[ServoTicks, _Mapping]]] = ..., rms_before_m: _Optional[float] = ..., rms_after_m: _Optional[float] = ..., rms_after_rounding_m: _Optional[float] = ..., max_after_m: _Optional[float] = ..., condition_number: _Optional[float] = ..., num_samples: _Optional[int] = ..., summary: _Optional[str] = ..., calibrated_config_yaml: _Optional[str] = ...) -> None: ...

class CalibrationEstimate(_message.Message):
    __slots__ = ["estimate", "fitted", "name", "nominal", "sigma"]
    ESTIMATE_FIELD_NUMBER: _ClassVar[int]
    FITTED_FIELD_NUMBER: _ClassVar[int]
    NAME_FIELD_NUMBER: _ClassVar[int]
    NOMINAL_FIELD_NUMBER: _ClassVar[int]
    SIGMA_FIELD_NUMBER: _ClassVar[int]
    estimate: float
    fitted: bool
    name: str
    nominal: float
    sigma: float
    def __init__(self, name: _Optional[str] = ..., fitted: bool = ..., nominal: _Optional[float] = ..., estimate: _Optional[float] = ..., sigma: _Optional[float] = ...) -> None: ...

class CalibrationSample(_message.Message):
    __slots__ = ["frame", "jaw_opening_m", "joints_rad", "observed"]
    FRAME_FIELD_NUMBER: _ClassVar[int]
    JAW_OPENING_M_FIELD_NUMBER: _ClassVar[int]
    JOINTS_RAD_FIELD_NUMBER: _ClassVar[int]
    OBSERVED_FIELD_NUMBER: _ClassVar[int]
    frame: SampleFrame
    jaw_opening_m: float
    joints_rad: _containers.RepeatedScalarFieldContainer[float]
    observed: Point3
    def __init__(self, joints_rad: _Optional[_Iterable[float]] = ..., jaw_opening_m: _Optional[float] = ..., frame: _Optional[_Union[SampleFrame, str]] = ..., observed: _Optional[_Union[Point3, _Mapping]] = ...) -> None: ...

class CheckStateRequest(_message.Message):
    __slots__ = ["jaw_opening_m", "joints_rad", "scene"]
    JAW_OPENING_M_FIELD_NUMBER: _ClassVar[int]
    JOINTS_RAD_FIELD_NUMBER: _ClassVar[int]
    SCENE_FIELD_NUMBER: _ClassVar[int]
    jaw_opening_m: float
    joints_rad: _containers.RepeatedScalarFieldContainer[float]
    scene: Scene
    def __init__(self, joints_rad: _Optional[_Iterable[float]] = ..., jaw_opening_m: _Optional[float] = ..., scene: _Optional[_Union[Scene, _Mapping]] = ...) -> None: ...

class CheckStateResponse(_message.Message):
    __slots__ = ["clearance_m", "closest_pair", "message", "valid"]
    CLEARANCE_M_FIELD_NUMBER: _ClassVar[int]
    CLOSEST_PAIR_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    VALID_FIELD_NUMBER: _ClassVar[int]
    clearance_m: float
    closest_pair: str
    message: str
    valid: bool
    def __init__(self, valid: bool = ..., message: _Optional[str] = ..., clearance_m: _Optional[float] = ..., closest_pair: _Optional[str] = ...) -> None: ...

class ComputeFkRequest(_message.Message):
    __slots__ = ["jaw_opening_m", "joints_rad"]
    JAW_OPENING_M_FIELD_NUMBER: _ClassVar[int]
    JOINTS_RAD_FIELD_NUMBER: _ClassVar[int]
    jaw_opening_m: float
    joints_rad: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, joints_rad: _Optional[_Iterable[float]] = ..., jaw_opening_m: _Optional[float] = ...) -> None: ...

class ComputeFkResponse(_message.Message):
    __slots__ = ["frames", "gripper_center", "gripper_reach_m", "jacobian", "limits_message", "quantization_error_m", "servo_ticks", "tilt_rad", "within_limits"]
    FRAMES_FIELD_NUMBER: _ClassVar[int]
    GRIPPER_CENTER_FIELD_NUMBER: _ClassVar[int]
    GRIPPER_REACH_M_FIELD_NUMBER: _ClassVar[int]
    JACOBIAN_FIELD_NUMBER: _ClassVar[int]
    LIMITS_MESSAGE_FIELD_NUMBER: _ClassVar[int]
    QUANTIZATION_ERROR_M_FIELD_NUMBER: _ClassVar[int]
    SERVO_TICKS_FIELD_NUMBER: _ClassVar[int]
    TILT_RAD_FIELD_NUMBER: _ClassVar[int]
    WITHIN_LIMITS_FIELD_NUMBER: _ClassVar[int]
    frames: _containers.RepeatedCompositeFieldContainer[LinkFrame]
    gripper_center: Point3
    gripper_reach_m: float
    jacobian: _containers.RepeatedScalarFieldContainer[float]
    limits_message: str
    quantization_error_m: float
    servo_ticks: _containers.RepeatedCompositeFieldContainer[ServoTicks]
    tilt_rad: float
    within_limits: bool
    def __init__(self, gripper_center: _Optional[_Union[Point3, _Mapping]] = ..., tilt_rad: _Optional[float] = ..., frames: _Optional[_Iterable[_Union[LinkFrame, _Mapping]]] = ..., jacobian: _Optional[_Iterable[float]] = ..., servo_ticks: _Optional[_Iterable[_Union[ServoTicks, _Mapping]]] = ..., quantization_error_m: _Optional[float] = ..., gripper_reach_m: _Optional[float] = ..., within_limits: bool = ..., limits_message: _Optional[str] = ...) -> None: ...

class ComputeIkBatchRequest(_message.Message):
    __slots__ = ["requests"]
    REQUESTS_FIELD_NUMBER: _ClassVar[int]
    requests: _containers.RepeatedCompositeFieldContainer[ComputeIkRequest]
    def __init__(self, requests: _Optional[_Iterable[_Union[ComputeIkRequest, _Mapping]]] = ...) -> None: ...

class ComputeIkBatchResponse(_message.Message):
    __slots__ = ["responses"]
    RESPONSES_FIELD_NUMBER: _ClassVar[int]
    responses: _containers.RepeatedCompositeFieldContainer[ComputeIkResponse]
    def __init__(self, responses: _Optional[_Iterable[_Union[ComputeIkResponse, _Mapping]]] = ...) -> None: ...

class ComputeIkPackedRequest(_message.Message):
    __slots__ = ["options", "targets_m"]
    OPTIONS_FIELD_NUMBER: _ClassVar[int]
    TARGETS_M_FIELD_NUMBER: _ClassVar[int]
    options: ComputeIkRequest
    targets_m: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, targets_m: _Optional[_Iterable[float]] = ..., options: _Optional[_Union[ComputeIkRequest, _Mapping]] = ...) -> None: ...

class ComputeIkPackedResponse(_message.Message):
    __slots__ = ["branch", "gripper_center_z_m", "jaw_opening_m", "joints_rad", "solution_count", "status"]
    BRANCH_FIELD_NUMBER: _ClassVar[int]
    GRIPPER_CENTER_Z_M_FIELD_NUMBER: _ClassVar[int]
    JAW_OPENING_M_FIELD_NUMBER: _ClassVar[int]
    JOINTS_RAD_FIELD_NUMBER: _ClassVar[int]
    SOLUTION_COUNT_FIELD_NUMBER: _ClassVar[int]
    STATUS_FIELD_NUMBER: _ClassVar[int]
    branch: _containers.RepeatedScalarFieldContainer[IkBranch]
    gripper_center_z_m: _containers.RepeatedScalarFieldContainer[float]
    jaw_opening_m: float
    joints_rad: _containers.RepeatedScalarFieldContainer[float]
    solution_count: _containers.RepeatedScalarFieldContainer[int]
    status: _containers.RepeatedScalarFieldContainer[IkStatus]
    def __init__(self, status: _Optional[_Iterable[_Union[IkStatus, str]]] = ..., solution_count: _Optional[_Iterable[int]] = ..., branch: _Optional[_Iterable[_Union[IkBranch, str]]] = ..., joints_rad: _Optional[_Iterable[float]] = ..., gripper_center_z_m: _Optional[_Iterable[float]] = ..., jaw_opening_m: _Optional[float] = ...) -> None: ...

class ComputeIkRequest(_message.Message):
    __slots__ = ["front_only", "height_window", "jaw_margin_m", "jaw_opening_m", "model", "omit_servo_ticks", "refinement", "target", "target_width_m", "wrist_roll_rad"]
    FRONT_ONLY_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_WINDOW_FIELD_NUMBER: _ClassVar[int]
    JAW_MARGIN_M_FIELD_NUMBER: _ClassVar[int]
    JAW_OPENING_M_FIELD_NUMBER: _ClassVar[int]
    MODEL_FIELD_NUMBER: _ClassVar[int]
    OMIT_SERVO_TICKS_FIELD_NUMBER: _ClassVar[int]
    REFINEMENT_FIELD_NUMBER: _ClassVar[int]
    TARGET_FIELD_NUMBER: _ClassVar[int]
    TARGET_WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    WRIST_ROLL_RAD_FIELD_NUMBER: _ClassVar[int]
    front_only: bool
    height_window: HeightWindow
    jaw_margin_m: float
    jaw_opening_m: float
    model: IkModel
    omit_servo_ticks: bool
    refinement: IkRefinementOptions
    target: Point3
    target_width_m: float
    wrist_roll_rad: float
    def __init__(self, target: _Optional[_Union[Point3, _Mapping]] = ..., model: _Optional[_Union[IkModel, str]] = ..., jaw_opening_m: _Optional[float] = ..., target_width_m: _Optional[float] = ..., jaw_margin_m: _Optional[float] = ..., height_window: _Optional[_Union[HeightWindow, _Mapping]] = ..., wrist_roll_rad: _Optional[float] = ..., front_only: bool = ..., omit_servo_ticks: bool = ..., refinement: _Optional[_Union[IkRefinementOptions, _Mapping]] = ...) -> None: ...

class ComputeIkResponse(_message.Message):
    __slots__ = ["gripper_reach_m", "jaw_opening_m", "message", "path", "position_error_m", "refine_cut_short", "refine_evaluations", "refine_time_s", "rejections", "solutions", "status"]
    GRIPPER_REACH_M_FIELD_NUMBER: _ClassVar[int]
    JAW_OPENING_M_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    PATH_FIELD_NUMBER: _ClassVar[int]
    POSITION_ERROR_M_FIELD_NUMBER: _ClassVar[int]
    REFINE_CUT_SHORT_FIELD_NUMBER: _ClassVar[int]
    REFINE_EVALUATIONS_FIELD_NUMBER: _ClassVar[int]
    REFINE_TIME_S_FIELD_NUMBER: _ClassVar[int]
    REJECTIONS_FIELD_NUMBER: _ClassVar[int]
    SOLUTIONS_FIELD_NUMBER: _ClassVar[int]
    STATUS_FIELD_NUMBER: _ClassVar[int]
    gripper_reach_m: float
    jaw_opening_m: float
    message: str
    path: IkPath
    position_error_m: float
    refine_cut_short: bool
    refine_evaluations: int
    refine_time_s: float
    rejections: _containers.RepeatedCompositeFieldContainer[IkRejection]
    solutions: _containers.RepeatedCompositeFieldContainer[IkSolution]
    status: IkStatus
    def __init__(self, status: _Optional[_Union[IkStatus, str]] = ..., message: _Optional[str] = ..., solutions: _Optional[_Iterable[_Union[IkSolution, _Mapping]]] = ..., rejections: _Optional[_Iterable[_Union[IkRejection, _Mapping]]] = ..., jaw_opening_m: _Optional[float] = ..., gripper_reach_m: _Optional[float] = ..., path: _Optional[_Union[IkPath, str]] = ..., position_error_m: _Optional[float] = ..., refine_evaluations: _Optional[int] = ..., refine_time_s: _Optional[float] = ..., refine_cut_short: bool = ...) -> None: ...

class CylinderObstacle(_message.Message):
    __slots__ = ["name", "padding_m", "radius_m", "x_m", "y_m", "z_max_m", "z_min_m"]
    NAME_FIELD_NUMBER: _ClassVar[int]
    PADDING_M_FIELD_NUMBER: _ClassVar[int]
    RADIUS_M_FIELD_NUMBER: _ClassVar[int]
    X_M_FIELD_NUMBER: _ClassVar[int]
    Y_M_FIELD_NUMBER: _ClassVar[int]
    Z_MAX_M_FIELD_NUMBER: _ClassVar[int]
    Z_MIN_M_FIELD_NUMBER: _ClassVar[int]
    name: str
    padding_m: float
    radius_m: float
    x_m: float
    y_m: float
    z_max_m: float
    z_min_m: float
    def __init__(self, name: _Optional[str] = ..., x_m: _Optional[float] = ..., y_m: _Optional[float] = ..., z_min_m: _Optional[float] = ..., z_max_m: _Optional[float] = ..., radius_m: _Optional[float] = ..., padding_m: _Optional[float] = ...) -> None: ...

class DetectTargetsRequest(_message.Message):
    __slots__ = ["method", "scan"]
    METHOD_FIELD_NUMBER: _ClassVar[int]
    SCAN_FIELD_NUMBER: _ClassVar[int]
    method: DetectionMethod
    scan: LaserScan
    def __init__(self, scan: _Optional[_Union[LaserScan, _Mapping]] = ..., method: _Optional[_Union[DetectionMethod, str]] = ...) -> None: ...

class DetectTargetsResponse(_message.Message):
    __slots__ = ["chosen_index", "live_scan", "method", "targets"]
    CHOSEN_INDEX_FIELD_NUMBER: _ClassVar[int]
    LIVE_SCAN_FIELD_NUMBER: _ClassVar[int]
    METHOD_FIELD_NUMBER: _ClassVar[int]
    TARGETS_FIELD_NUMBER: _ClassVar[int]
    chosen_index: int
    live_scan: LaserScan
    method: DetectionMethod
    targets: _containers.RepeatedCompositeFieldContainer[DetectedTarget]
    def __init__(self, method: _Optional[_Union[DetectionMethod, str]] = ..., targets: _Optional[_Iterable[_Union[DetectedTarget, _Mapping]]] = ..., chosen_index: _Optional[int] = ..., live_scan: _Optional[_Union[LaserScan, _Mapping]] = ...) -> None: ...

class DetectedTarget(_message.Message):
    __slots__ = ["center_arm", "center_sensor", "center_sigma_m", "first_ray", "fit_rms_m", "graspable", "last_ray", "num_points", "radius_m", "radius_sigma_m", "range_m", "reach_m", "reason", "shape", "verdict", "width_m"]
    CENTER_ARM_FIELD_NUMBER: _ClassVar[int]
    CENTER_SENSOR_FIELD_NUMBER: _ClassVar[int]
    CENTER_SIGMA_M_FIELD_NUMBER: _ClassVar[int]
    FIRST_RAY_FIELD_NUMBER: _ClassVar[int]
    FIT_RMS_M_FIELD_NUMBER: _ClassVar[int]
    GRASPABLE_FIELD_NUMBER: _ClassVar[int]
    LAST_RAY_FIELD_NUMBER: _ClassVar[int]
    NUM_POINTS_FIELD_NUMBER: _ClassVar[int]
    RADIUS_M_FIELD_NUMBER: _ClassVar[int]
    RADIUS_SIGMA_M_FIELD_NUMBER: _ClassVar[int]
    RANGE_M_FIELD_NUMBER: _ClassVar[int]
    REACH_M_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    SHAPE_FIELD_NUMBER: _ClassVar[int]
    VERDICT_FIELD_NUMBER: _ClassVar[int]
    WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    center_arm: Point3
    center_sensor: Point3
    center_sigma_m: float
    first_ray: int
    fit_rms_m: float
    graspable: bool
    last_ray: int
    num_points: int
    radius_m: float
    radius_sigma_m: float
    range_m: float
    reach_m: float
    reason: str
    shape: str
    verdict: str
    width_m: float
    def __init__(self, shape: _Optional[str] = ..., first_ray: _Optional[int] = ..., last_ray: _Optional[int] = ..., num_points: _Optional[int] = ..., center_sensor: _Optional[_Union[Point3, _Mapping]] = ..., center_arm: _Optional[_Union[Point3, _Mapping]] = ..., radius_m: _Optional[float] = ..., width_m: _Optional[float] = ..., range_m: _Optional[float] = ..., reach_m: _Optional[float] = ..., center_sigma_m: _Optional[float] = ..., radius_sigma_m: _Optional[float] = ..., fit_rms_m: _Optional[float] = ..., graspable: bool = ..., verdict: _Optional[str] = ..., reason: _Optional[str] = ...) -> None: ...

class GetArmModelRequest(_message.Message):
    __slots__ = []
    def __init__(self) -> None: ...

class GetSimTruthRequest(_message.Message):
    __slots__ = ["events_after"]
    EVENTS_AFTER_FIELD_NUMBER: _ClassVar[int]
    events_after: int
    def __init__(self, events_after: _Optional[int] = ...) -> None: ...

class GrabEvent(_message.Message):
    __slots__ = ["condition", "final", "grip_attempts", "joints_rad", "message", "outcome", "previous_state", "replans", "state", "target", "time_s"]
    CONDITION_FIELD_NUMBER: _ClassVar[int]
    FINAL_FIELD_NUMBER: _ClassVar[int]
    GRIP_ATTEMPTS_FIELD_NUMBER: _ClassVar[int]
    JOINTS_RAD_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    OUTCOME_FIELD_NUMBER: _ClassVar[int]
    PREVIOUS_STATE_FIELD_NUMBER: _ClassVar[int]
    REPLANS_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    TARGET_FIELD_NUMBER: _ClassVar[int]
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    condition: str
    final: bool
    grip_attempts: int
    joints_rad: _containers.RepeatedScalarFieldContainer[float]
    message: str
    outcome: GrabOutcome
    previous_state: GrabState
    replans: int
    state: GrabState
    target: Point3
    time_s: float
    def __init__(self, state: _Optional[_Union[GrabState, str]] = ..., previous_state: _Optional[_Union[GrabState, str]] = ..., condition: _Optional[str] = ..., message: _Optional[str] = ..., target: _Optional[_Union[Point3, _Mapping]] = ..., joints_rad: _Optional[_Iterable[float]] = ..., time_s: _Optional[float] = ..., final: bool = ..., outcome: _Optional[_Union[GrabOutcome, str]] = ..., grip_attempts: _Optional[int] = ..., replans: _Optional[int] = ...) -> None: ...

class GrabOptions(_message.Message):
    __slots__ = ["max_grip_attempts"]
    MAX_GRIP_ATTEMPTS_FIELD_NUMBER: _ClassVar[int]
    max_grip_attempts: int
    def __init__(self, max_grip_attempts: _Optional[int] = ...) -> None: ...

class GrabRequest(_message.Message):
    __slots__ = ["nearest", "options", "place", "point"]
    NEAREST_FIELD_NUMBER: _ClassVar[int]
    OPTIONS_FIELD_NUMBER: _ClassVar[int]
    PLACE_FIELD_NUMBER: _ClassVar[int]
    POINT_FIELD_NUMBER: _ClassVar[int]
    nearest: bool
    options: GrabOptions
    place: Point3
    point: Point3
    def __init__(self, point: _Optional[_Union[Point3, _Mapping]] = ..., nearest: bool = ..., place: _Optional[_Union[Point3, _Mapping]] = ..., options: _Optional[_Union[GrabOptions, _Mapping]] = ...) -> None: ...

class HeightWindow(_message.Message):
    __slots__ = ["max_height_m", "min_height_m"]
    MAX_HEIGHT_M_FIELD_NUMBER: _ClassVar[int]
    MIN_HEIGHT_M_FIELD_NUMBER: _ClassVar[int]
    max_height_m: float
    min_height_m: float
    def __init__(self, min_height_m: _Optional[float] = ..., max_height_m: _Optional[float] = ...) -> None: ...

class HeldObject(_message.Message):
    __slots__ = ["height_m", "padding_m", "radius_m"]
    HEIGHT_M_FIELD_NUMBER: _ClassVar[int]
    PADDING_M_FIELD_NUMBER: _ClassVar[int]
    RADIUS_M_FIELD_NUMBER: _ClassVar[int]
    height_m: float
    padding_m: float
    radius_m: float
    def __init__(self, radius_m: _Optional[float] = ..., height_m: _Optional[float] = ..., padding_m: _Optional[float] = ...) -> None: ...

class HomeRequest(_message.Message):
    __slots__ = []
    def __init__(self) -> None: ...

class HomeResponse(_message.Message):
    __slots__ = ["message"]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    message: str
    def __init__(self, message: _Optional[str] = ...) -> None: ...

class IkRefinementOptions(_message.Message):
    __slots__ = ["allow_approximate", "disabled", "exact_height", "max_deviation_m", "max_evaluations", "objective", "position_tolerance_m", "seed_joints_rad", "tilt_tolerance_rad", "time_cap_s"]
    ALLOW_APPROXIMATE_FIELD_NUMBER: _ClassVar[int]
    DISABLED_FIELD_NUMBER: _ClassVar[int]
    EXACT_HEIGHT_FIELD_NUMBER: _ClassVar[int]
    MAX_DEVIATION_M_FIELD_NUMBER: _ClassVar[int]
    MAX_EVALUATIONS_FIELD_NUMBER: _ClassVar[int]
    OBJECTIVE_FIELD_NUMBER: _ClassVar[int]
    POSITION_TOLERANCE_M_FIELD_NUMBER: _ClassVar[int]
    SEED_JOINTS_RAD_FIELD_NUMBER: _ClassVar[int]
    TILT_TOLERANCE_RAD_FIELD_NUMBER: _ClassVar[int]
    TIME_CAP_S_FIELD_NUMBER: _ClassVar[int]
    allow_approximate: bool
    disabled: bool
    exact_height: bool
    max_deviation_m: float
    max_evaluations: int
    objective: IkObjective
    position_tolerance_m: float
    seed_joints_rad: _containers.RepeatedScalarFieldContainer[float]
    tilt_tolerance_rad: float
    time_cap_s: float
    def __init__(self, disabled: bool = ..., objective: _Optional[_Union[IkObjective, str]] = ..., seed_joints_rad: _Optional[_Iterable[float]] = ..., position_tolerance_m: _Optional[float] = ..., tilt_tolerance_rad: _Optional[float] = ..., exact_height: bool = ..., allow_approximate: bool = ..., max_deviation_m: _Optional[float] = ..., time_cap_s: _Optional[float] = ..., max_evaluations: _Optional[int] = ...) -> None: ...

class IkRejection(_message.Message):
    __slots__ = ["branch", "joint", "limit", "status", "value"]
    BRANCH_FIELD_NUMBER: _ClassVar[int]
    JOINT_FIELD_NUMBER: _ClassVar[int]
    LIMIT_FIELD_NUMBER: _ClassVar[int]
    STATUS_FIELD_NUMBER: _ClassVar[int]
    VALUE_FIELD_NUMBER: _ClassVar[int]
    branch: IkBranch
    joint: str
    limit: float
    status: IkStatus
    value: float
    def __init__(self, status: _Optional[_Union[IkStatus, str]] = ..., branch: _Optional[_Union[IkBranch, str]] = ..., joint: _Optional[str] = ..., value: _Optional[float] = ..., limit: _Optional[float] = ...) -> None: ...

class IkSolution(_message.Message):
    __slots__ = ["branch", "gripper_center", "joints_rad", "quantization_error_m", "servo_ticks", "tilt_rad"]
    BRANCH_FIELD_NUMBER: _ClassVar[int]
    GRIPPER_CENTER_FIELD_NUMBER: _ClassVar[int]
    JOINTS_RAD_FIELD_NUMBER: _ClassVar[int]
    QUANTIZATION_ERROR_M_FIELD_NUMBER: _ClassVar[int]
    SERVO_TICKS_FIELD_NUMBER: _ClassVar[int]
    TILT_RAD_FIELD_NUMBER: _ClassVar[int]
    branch: IkBranch
    gripper_center: Point3
    joints_rad: _containers.RepeatedScalarFieldContainer[float]
    quantization_error_m: float
    servo_ticks: _containers.RepeatedCompositeFieldContainer[ServoTicks]
    tilt_rad: float
    def __init__(self, branch: _Optional[_Union[IkBranch, str]] = ..., joints_rad: _Optional[_Iterable[float]] = ..., gripper_center: _Optional[_Union[Point3, _Mapping]] = ..., tilt_rad: _Optional[float] = ..., servo_ticks: _Optional[_Iterable[_Union[ServoTicks, _Mapping]]] = ..., quantization_error_m: _Optional[float] = ...) -> None: ...

class InjectSimFaultRequest(_message.Message):
    __slots__ = ["alarm_bits", "count", "kind", "servo_id"]
    ALARM_BITS_FIELD_NUMBER: _ClassVar[int]
    COUNT_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    SERVO_ID_FIELD_NUMBER: _ClassVar[int]
    alarm_bits: int
    count: int
    kind: SimFaultKind
    servo_id: int
    def __init__(self, kind: _Optional[_Union[SimFaultKind, str]] = ..., servo_id: _Optional[int] = ..., count: _Optional[int] = ..., alarm_bits: _Optional[int] = ...) -> None: ...

class InjectSimFaultResponse(_message.Message):
    __slots__ = []
    def __init__(self) -> None: ...

class JointGoal(_message.Message):
    __slots__ = ["joints_rad"]
    JOINTS_RAD_FIELD_NUMBER: _ClassVar[int]
    joints_rad: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, joints_rad: _Optional[_Iterable[float]] = ...) -> None: ...

class JointInfo(_message.Message):
    __slots__ = ["max_acceleration_rad_per_s2", "max_rad", "max_velocity_rad_per_s", "min_rad", "name", "neutral_rad", "servos"]
    MAX_ACCELERATION_RAD_PER_S2_FIELD_NUMBER: _ClassVar[int]
    MAX_RAD_FIELD_NUMBER: _ClassVar[int]
    MAX_VELOCITY_RAD_PER_S_FIELD_NUMBER: _ClassVar[int]
    MIN_RAD_FIELD_NUMBER: _ClassVar[int]
    NAME_FIELD_NUMBER: _ClassVar[int]
    NEUTRAL_RAD_FIELD_NUMBER: _ClassVar[int]
    SERVOS_FIELD_NUMBER: _ClassVar[int]
    max_acceleration_rad_per_s2: float
    max_rad: float
    max_velocity_rad_per_s: float
    min_rad: float
    name: str
    neutral_rad: float
    servos: _containers.RepeatedCompositeFieldContainer[Servo]
    def __init__(self, name: _Optional[str] = ..., min_rad: _Optional[float] = ..., max_rad: _Optional[float] = ..., max_velocity_rad_per_s: _Optional[float] = ..., max_acceleration_rad_per_s2: _Optional[float] = ..., servos: _Optional[_Iterable[_Union[Servo, _Mapping]]] = ..., neutral_rad: _Optional[float] = ...) -> None: ...

class JointTrajectory(_message.Message):
    __slots__ = ["duration_s", "points"]
    DURATION_S_FIELD_NUMBER: _ClassVar[int]
    POINTS_FIELD_NUMBER: _ClassVar[int]
    duration_s: float
    points: _containers.RepeatedCompositeFieldContainer[TrajectoryPoint]
    def __init__(self, points: _Optional[_Iterable[_Union[TrajectoryPoint, _Mapping]]] = ..., duration_s: _Optional[float] = ...) -> None: ...

class LaserScan(_message.Message):
    __slots__ = ["angle_increment_rad", "angle_max_rad", "angle_min_rad", "range_max_m", "range_min_m", "ranges_m", "scan_time_s", "time_increment_s"]
    ANGLE_INCREMENT_RAD_FIELD_NUMBER: _ClassVar[int]
    ANGLE_MAX_RAD_FIELD_NUMBER: _ClassVar[int]
    ANGLE_MIN_RAD_FIELD_NUMBER: _ClassVar[int]
    RANGES_M_FIELD_NUMBER: _ClassVar[int]
    RANGE_MAX_M_FIELD_NUMBER: _ClassVar[int]
    RANGE_MIN_M_FIELD_NUMBER: _ClassVar[int]
    SCAN_TIME_S_FIELD_NUMBER: _ClassVar[int]
    TIME_INCREMENT_S_FIELD_NUMBER: _ClassVar[int]
    angle_increment_rad: float
    angle_max_rad: float
    angle_min_rad: float
    range_max_m: float
    range_min_m: float
    ranges_m: _containers.RepeatedScalarFieldContainer[float]
    scan_time_s: float
    time_increment_s: float
    def __init__(self, angle_min_rad: _Optional[float] = ..., angle_max_rad: _Optional[float] = ..., angle_increment_rad: _Optional[float] = ..., time_increment_s: _Optional[float] = ..., scan_time_s: _Optional[float] = ..., range_min_m: _Optional[float] = ..., range_max_m: _Optional[float] = ..., ranges_m: _Optional[_Iterable[float]] = ...) -> None: ...

class LevelGraspGoal(_message.Message):
    __slots__ = ["approach_distance_m", "height_window", "x_m", "y_m"]
    APPROACH_DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_WINDOW_FIELD_NUMBER: _ClassVar[int]
    X_M_FIELD_NUMBER: _ClassVar[int]
    Y_M_FIELD_NUMBER: _ClassVar[int]
    approach_distance_m: float
    height_window: HeightWindow
    x_m: float
    y_m: float
    def __init__(self, x_m: _Optional[float] = ..., y_m: _Optional[float] = ..., approach_distance_m: _Optional[float] = ..., height_window: _Optional[_Union[HeightWindow, _Mapping]] = ...) -> None: ...

class LinkFrame(_message.Message):
    __slots__ = ["name", "pose"]
    NAME_FIELD_NUMBER: _ClassVar[int]
    POSE_FIELD_NUMBER: _ClassVar[int]
    name: str
    pose: Pose
    def __init__(self, name: _Optional[str] = ..., pose: _Optional[_Union[Pose, _Mapping]] = ...) -> None: ...

class MotionGoal(_message.Message):
    __slots__ = ["front_only", "joints", "level_grasp", "position", "wrist_roll_rad"]
    FRONT_ONLY_FIELD_NUMBER: _ClassVar[int]
    JOINTS_FIELD_NUMBER: _ClassVar[int]
    LEVEL_GRASP_FIELD_NUMBER: _ClassVar[int]
    POSITION_FIELD_NUMBER: _ClassVar[int]
    WRIST_ROLL_RAD_FIELD_NUMBER: _ClassVar[int]
    front_only: bool
    joints: JointGoal
    level_grasp: LevelGraspGoal
    position: Point3
    wrist_roll_rad: float
    def __init__(self, joints: _Optional[_Union[JointGoal, _Mapping]] = ..., position: _Optional[_Union[Point3, _Mapping]] = ..., level_grasp: _Optional[_Union[LevelGraspGoal, _Mapping]] = ..., wrist_roll_rad: _Optional[float] = ..., front_only: bool = ...) -> None: ...

class MotionPlanRequest(_message.Message):
    __slots__ = ["acceleration_scaling", "append_approach", "append_lift_retreat", "control_period_s", "goal", "grasp_cylinder_index", "jaw_opening_m", "lift_height_m", "max_planner_iterations", "planner_id", "report_clearance", "scene", "seed", "skip_simplify", "skip_smooth", "start_joints_rad", "time_budget_s", "velocity_scaling"]
    ACCELERATION_SCALING_FIELD_NUMBER: _ClassVar[int]
    APPEND_APPROACH_FIELD_NUMBER: _ClassVar[int]
    APPEND_LIFT_RETREAT_FIELD_NUMBER: _ClassVar[int]
    CONTROL_PERIOD_S_FIELD_NUMBER: _ClassVar[int]
    GOAL_FIELD_NUMBER: _ClassVar[int]
    GRASP_CYLINDER_INDEX_FIELD_NUMBER: _ClassVar[int]
    JAW_OPENING_M_FIELD_NUMBER: _ClassVar[int]
    LIFT_HEIGHT_M_FIELD_NUMBER: _ClassVar[int]
    MAX_PLANNER_ITERATIONS_FIELD_NUMBER: _ClassVar[int]
    PLANNER_ID_FIELD_NUMBER: _ClassVar[int]
    REPORT_CLEARANCE_FIELD_NUMBER: _ClassVar[int]
    SCENE_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    SKIP_SIMPLIFY_FIELD_NUMBER: _ClassVar[int]
    SKIP_SMOOTH_FIELD_NUMBER: _ClassVar[int]
    START_JOINTS_RAD_FIELD_NUMBER: _ClassVar[int]
    TIME_BUDGET_S_FIELD_NUMBER: _ClassVar[int]
    VELOCITY_SCALING_FIELD_NUMBER: _ClassVar[int]
    acceleration_scaling: float
    append_approach: bool
    append_lift_retreat: bool
    control_period_s: float
    goal: MotionGoal
    grasp_cylinder_index: int
    jaw_opening_m: float
    lift_height_m: float
    max_planner_iterations: int
    planner_id: str
    report_clearance: bool
    scene: Scene
    seed: int
    skip_simplify: bool
    skip_smooth: bool
    start_joints_rad: _containers.RepeatedScalarFieldContainer[float]
    time_budget_s: float
    velocity_scaling: float
    def __init__(self, start_joints_rad: _Optional[_Iterable[float]] = ..., jaw_opening_m: _Optional[float] = ..., goal: _Optional[_Union[MotionGoal, _Mapping]] = ..., scene: _Optional[_Union[Scene, _Mapping]] = ..., planner_id: _Optional[str] = ..., time_budget_s: _Optional[float] = ..., seed: _Optional[int] = ..., max_planner_iterations: _Optional[int] = ..., velocity_scaling: _Optional[float] = ..., acceleration_scaling: _Optional[float] = ..., control_period_s: _Optional[float] = ..., skip_simplify: bool = ..., skip_smooth: bool = ..., append_approach: bool = ..., grasp_cylinder_index: _Optional[int] = ..., append_lift_retreat: bool = ..., lift_height_m: _Optional[float] = ..., report_clearance: bool = ...) -> None: ...

class MotionPlanResponse(_message.Message):
    __slots__ = ["approach", "code", "lift", "message", "path", "retreat", "stats", "trajectory"]
    APPROACH_FIELD_NUMBER: _ClassVar[int]
    CODE_FIELD_NUMBER: _ClassVar[int]
    LIFT_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    PATH_FIELD_NUMBER: _ClassVar[int]
    RETREAT_FIELD_NUMBER: _ClassVar[int]
    STATS_FIELD_NUMBER: _ClassVar[int]
    TRAJECTORY_FIELD_NUMBER: _ClassVar[int]
    approach: JointTrajectory
    code: PlanCode
    lift: JointTrajectory
    message: str
    path: _containers.RepeatedCompositeFieldContainer[Waypoint]
    retreat: JointTrajectory
    stats: PlanStats
    trajectory: JointTrajectory
    def __init__(self, code: _Optional[_Union[PlanCode, str]] = ..., message: _Optional[str] = ..., path: _Optional[_Iterable[_Union[Waypoint, _Mapping]]] = ..., trajectory: _Optional[_Union[JointTrajectory, _Mapping]] = ..., approach: _Optional[_Union[JointTrajectory, _Mapping]] = ..., lift: _Optional[_Union[JointTrajectory, _Mapping]] = ..., retreat: _Optional[_Union[JointTrajectory, _Mapping]] = ..., stats: _Optional[_Union[PlanStats, _Mapping]] = ...) -> None: ...

class PlaceRequest(_message.Message):
    __slots__ = ["place"]
    PLACE_FIELD_NUMBER: _ClassVar[int]
    place: Point3
    def __init__(self, place: _Optional[_Union[Point3, _Mapping]] = ...) -> None: ...

class PlaceResponse(_message.Message):
    __slots__ = []
    def __init__(self) -> None: ...

class PlanStats(_message.Message):
    __slots__ = ["collision_checks", "direct_connection", "goal_branch", "min_clearance_m", "parameterize_s", "path_length_rad", "planner_id", "planning_s", "seed", "simplify_s", "total_s"]
    COLLISION_CHECKS_FIELD_NUMBER: _ClassVar[int]
    DIRECT_CONNECTION_FIELD_NUMBER: _ClassVar[int]
    GOAL_BRANCH_FIELD_NUMBER: _ClassVar[int]
    MIN_CLEARANCE_M_FIELD_NUMBER: _ClassVar[int]
    PARAMETERIZE_S_FIELD_NUMBER: _ClassVar[int]
    PATH_LENGTH_RAD_FIELD_NUMBER: _ClassVar[int]
    PLANNER_ID_FIELD_NUMBER: _ClassVar[int]
    PLANNING_S_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    SIMPLIFY_S_FIELD_NUMBER: _ClassVar[int]
    TOTAL_S_FIELD_NUMBER: _ClassVar[int]
    collision_checks: int
    direct_connection: bool
    goal_branch: IkBranch
    min_clearance_m: float
    parameterize_s: float
    path_length_rad: float
    planner_id: str
    planning_s: float
    seed: int
    simplify_s: float
    total_s: float
    def __init__(self, total_s: _Optional[float] = ..., planning_s: _Optional[float] = ..., simplify_s: _Optional[float] = ..., parameterize_s: _Optional[float] = ..., seed: _Optional[int] = ..., direct_connection: bool = ..., goal_branch: _Optional[_Union[IkBranch, str]] = ..., path_length_rad: _Optional[float] = ..., min_clearance_m: _Optional[float] = ..., collision_checks: _Optional[int] = ..., planner_id: _Optional[str] = ...) -> None: ...

class Point3(_message.Message):
    __slots__ = ["x_m", "y_m", "z_m"]
    X_M_FIELD_NUMBER: _ClassVar[int]
    Y_M_FIELD_NUMBER: _ClassVar[int]
    Z_M_FIELD_NUMBER: _ClassVar[int]
    x_m: float
    y_m: float
    z_m: float
    def __init__(self, x_m: _Optional[float] = ..., y_m: _Optional[float] = ..., z_m: _Optional[float] = ...) -> None: ...

class Pose(_message.Message):
    __slots__ = ["orientation", "position"]
    ORIENTATION_FIELD_NUMBER: _ClassVar[int]
    POSITION_FIELD_NUMBER: _ClassVar[int]
    orientation: Quaternion
    position: Point3
    def __init__(self, position: _Optional[_Union[Point3, _Mapping]] = ..., orientation: _Optional[_Union[Quaternion, _Mapping]] = ...) -> None: ...

class Quaternion(_message.Message):
    __slots__ = ["w", "x", "y", "z"]
    W_FIELD_NUMBER: _ClassVar[int]
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    Z_FIELD_NUMBER: _ClassVar[int]
    w: float
    x: float
    y: float
    z: float
    def __init__(self, x: _Optional[float] = ..., y: _Optional[float] = ..., z: _Optional[float] = ..., w: _Optional[float] = ...) -> None: ...

class Scene(_message.Message):
    __slots__ = ["boxes", "cylinders", "held_object"]
    BOXES_FIELD_NUMBER: _ClassVar[int]
    CYLINDERS_FIELD_NUMBER: _ClassVar[int]
    HELD_OBJECT_FIELD_NUMBER: _ClassVar[int]
    boxes: _containers.RepeatedCompositeFieldContainer[BoxObstacle]
    cylinders: _containers.RepeatedCompositeFieldContainer[CylinderObstacle]
    held_object: HeldObject
    def __init__(self, cylinders: _Optional[_Iterable[_Union[CylinderObstacle, _Mapping]]] = ..., boxes: _Optional[_Iterable[_Union[BoxObstacle, _Mapping]]] = ..., held_object: _Optional[_Union[HeldObject, _Mapping]] = ...) -> None: ...

class Servo(_message.Message):
    __slots__ = ["direction", "id", "zero_offset_ticks"]
    DIRECTION_FIELD_NUMBER: _ClassVar[int]
    ID_FIELD_NUMBER: _ClassVar[int]
    ZERO_OFFSET_TICKS_FIELD_NUMBER: _ClassVar[int]
    direction: int
    id: int
    zero_offset_ticks: int
    def __init__(self, id: _Optional[int] = ..., direction: _Optional[int] = ..., zero_offset_ticks: _Optional[int] = ...) -> None: ...

class ServoStatus(_message.Message):
    __slots__ = ["alarm_bits", "id", "load", "position_ticks", "speed"]
    ALARM_BITS_FIELD_NUMBER: _ClassVar[int]
    ID_FIELD_NUMBER: _ClassVar[int]
    LOAD_FIELD_NUMBER: _ClassVar[int]
    POSITION_TICKS_FIELD_NUMBER: _ClassVar[int]
    SPEED_FIELD_NUMBER: _ClassVar[int]
    alarm_bits: int
    id: int
    load: int
    position_ticks: int
    speed: int
    def __init__(self, id: _Optional[int] = ..., position_ticks: _Optional[int] = ..., speed: _Optional[int] = ..., load: _Optional[int] = ..., alarm_bits: _Optional[int] = ...) -> None: ...

class ServoTicks(_message.Message):
    __slots__ = ["id", "ticks"]
    ID_FIELD_NUMBER: _ClassVar[int]
    TICKS_FIELD_NUMBER: _ClassVar[int]
    id: int
    ticks: int
    def __init__(self, id: _Optional[int] = ..., ticks: _Optional[int] = ...) -> None: ...

class SimEvent(_message.Message):
    __slots__ = ["detail", "kind", "object", "seq", "time_s"]
    DETAIL_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    OBJECT_FIELD_NUMBER: _ClassVar[int]
    SEQ_FIELD_NUMBER: _ClassVar[int]
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    detail: str
    kind: str
    object: str
    seq: int
    time_s: float
    def __init__(self, seq: _Optional[int] = ..., time_s: _Optional[float] = ..., kind: _Optional[str] = ..., object: _Optional[str] = ..., detail: _Optional[str] = ...) -> None: ...

class SimObject(_message.Message):
    __slots__ = ["grasped", "is_static", "name", "position", "qw", "qx", "qy", "qz", "speed_m_per_s", "tilt_rad", "tipped"]
    GRASPED_FIELD_NUMBER: _ClassVar[int]
    IS_STATIC_FIELD_NUMBER: _ClassVar[int]
    NAME_FIELD_NUMBER: _ClassVar[int]
    POSITION_FIELD_NUMBER: _ClassVar[int]
    QW_FIELD_NUMBER: _ClassVar[int]
    QX_FIELD_NUMBER: _ClassVar[int]
    QY_FIELD_NUMBER: _ClassVar[int]
    QZ_FIELD_NUMBER: _ClassVar[int]
    SPEED_M_PER_S_FIELD_NUMBER: _ClassVar[int]
    TILT_RAD_FIELD_NUMBER: _ClassVar[int]
    TIPPED_FIELD_NUMBER: _ClassVar[int]
    grasped: bool
    is_static: bool
    name: str
    position: Point3
    qw: float
    qx: float
    qy: float
    qz: float
    speed_m_per_s: float
    tilt_rad: float
    tipped: bool
    def __init__(self, name: _Optional[str] = ..., is_static: bool = ..., position: _Optional[_Union[Point3, _Mapping]] = ..., qw: _Optional[float] = ..., qx: _Optional[float] = ..., qy: _Optional[float] = ..., qz: _Optional[float] = ..., tilt_rad: _Optional[float] = ..., speed_m_per_s: _Optional[float] = ..., grasped: bool = ..., tipped: bool = ...) -> None: ...

class SimTruth(_message.Message):
    __slots__ = ["events", "joints_rad", "last_seq", "objects", "time_s", "unsafe_commands"]
    EVENTS_FIELD_NUMBER: _ClassVar[int]
    JOINTS_RAD_FIELD_NUMBER: _ClassVar[int]
    LAST_SEQ_FIELD_NUMBER: _ClassVar[int]
    OBJECTS_FIELD_NUMBER: _ClassVar[int]
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    UNSAFE_COMMANDS_FIELD_NUMBER: _ClassVar[int]
    events: _containers.RepeatedCompositeFieldContainer[SimEvent]
    joints_rad: _containers.RepeatedScalarFieldContainer[float]
    last_seq: int
    objects: _containers.RepeatedCompositeFieldContainer[SimObject]
    time_s: float
    unsafe_commands: int
    def __init__(self, time_s: _Optional[float] = ..., joints_rad: _Optional[_Iterable[float]] = ..., objects: _Optional[_Iterable[_Union[SimObject, _Mapping]]] = ..., events: _Optional[_Iterable[_Union[SimEvent, _Mapping]]] = ..., last_seq: _Optional[int] = ..., unsafe_commands: _Optional[int] = ...) -> None: ...

class StopRequest(_message.Message):
    __slots__ = ["mode"]
    MODE_FIELD_NUMBER: _ClassVar[int]
    mode: StopMode
    def __init__(self, mode: _Optional[_Union[StopMode, str]] = ...) -> None: ...

class StopResponse(_message.Message):
    __slots__ = ["motion_was_running"]
    MOTION_WAS_RUNNING_FIELD_NUMBER: _ClassVar[int]
    motion_was_running: bool
    def __init__(self, motion_was_running: bool = ...) -> None: ...

class TrajectoryPoint(_message.Message):
    __slots__ = ["positions_rad", "time_from_start_s", "velocities_rad_per_s"]
    POSITIONS_RAD_FIELD_NUMBER: _ClassVar[int]
    TIME_FROM_START_S_FIELD_NUMBER: _ClassVar[int]
    VELOCITIES_RAD_PER_S_FIELD_NUMBER: _ClassVar[int]
    positions_rad: _containers.RepeatedScalarFieldContainer[float]
    time_from_start_s: float
    velocities_rad_per_s: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, time_from_start_s: _Optional[float] = ..., positions_rad: _Optional[_Iterable[float]] = ..., velocities_rad_per_s: _Optional[_Iterable[float]] = ...) -> None: ...

class WatchStateRequest(_message.Message):
    __slots__ = ["rate_hz"]
    RATE_HZ_FIELD_NUMBER: _ClassVar[int]
    rate_hz: float
    def __init__(self, rate_hz: _Optional[float] = ...) -> None: ...

class Waypoint(_message.Message):
    __slots__ = ["joints_rad"]
    JOINTS_RAD_FIELD_NUMBER: _ClassVar[int]
    joints_rad: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, joints_rad: _Optional[_Iterable[float]] = ...) -> None: ...

class IkModel(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = []

class IkBranch(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = []

class IkStatus(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = []

class IkPath(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = []

class IkObjective(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = []

class SampleFrame(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = []

class DetectionMethod(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = []

class PlanCode(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = []

class GrabState(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = []

class GrabOutcome(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = []

class StopMode(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = []

class SimFaultKind(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = []
