"""Former name of `anymal_bringup.slip_run`: `python -m anymal_bringup.slip_test` still runs it.

Kept only for callers outside the ROS packages that still use the old module path; the console
script (`anymal_slip_test`) and the launch file use `slip_run`.
"""

from anymal_bringup.slip_run import main

if __name__ == "__main__":
    raise SystemExit(main())
