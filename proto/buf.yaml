# buf lint and buf breaking for the public API (scripts/lint-proto, run in CI).
version: v2
lint:
  use:
    - STANDARD
  except:
    # The names the design fixes (ARCHITECTURE.md): the service is armplan.v1.ArmPlanner, and
    # messages mirror MoveIt's vocabulary (MotionPlanRequest/Response) and the state types the
    # streams carry (GrabEvent, ArmState) rather than one <Rpc>Request/<Rpc>Response pair each.
    - SERVICE_SUFFIX
    - RPC_REQUEST_STANDARD_NAME
    - RPC_RESPONSE_STANDARD_NAME
    - RPC_REQUEST_RESPONSE_UNIQUE
breaking:
  use:
    - FILE
