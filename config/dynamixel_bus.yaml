# Dynamixel bus settings for the CrustCrawler's AX-18A servos (drivers/dynamixel/bus_config.h).
# Servo IDs, directions and zero offsets live in crustcrawler_ax18a.yaml; this file is the wire.
baud_bps: 1000000            # AX-18A factory rate (baud register 1)
max_attempts: 3              # tries per transaction before an error
latency_allowance_s: 0.004   # added to each reply timeout (FTDI latency timer at 1 ms)
reopen_interval_s: 0.5       # a port that failed (adapter unplugged) is reopened at most this often
return_delay_code: 0         # written at start: 2 us units, factory 250 = 500 us
status_return_level: 2       # written at start: 0 ping only, 1 + read, 2 all
gripper:
  load_threshold: 300        # stop closing at this present load (0.1 % units); seed §3.1: tune on the arm
  moving_speed: 100          # closing speed (0.111 rpm units)
  close_timeout_s: 3.0
  poll_period_s: 0.005
