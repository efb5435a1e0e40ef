# Dynamixel bus settings of `armplan-server --sim` (the default there): the wire of
# dynamixel_bus.yaml with a looser reply timeout, since the emulated servos answer from the twin.
baud_bps: 1000000            # AX-18A factory rate (baud register 1)
max_attempts: 5              # tries per transaction before an error
latency_allowance_s: 0.05    # the twin in-process: the emulator waits for the physics lock, and the host is shared
reopen_interval_s: 0.5       # a port that failed is reopened at most this often
return_delay_code: 0         # written at start: 2 us units, factory 250 = 500 us
status_return_level: 2       # written at start: 0 ping only, 1 + read, 2 all
gripper:
  load_threshold: 300        # stop closing at this present load (0.1 % units); seed §3.1: tune on the arm
  moving_speed: 100          # closing speed (0.111 rpm units)
  close_timeout_s: 3.0
  poll_period_s: 0.005
