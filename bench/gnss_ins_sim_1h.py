"""gnss-ins-sim (Aceinna) simulating a still IMU for 1 h at 100 Hz, its data saved as CSV.

    python bench/gnss_ins_sim_1h.py OUTDIR        # with gnss_ins_sim importable

The run bench/gnss_ins_sim.sh times against accelsim. A still IMU (one 3600 s segment of
zero command, the motion-definition format of gnss-ins-sim's demo files), its built-in
'low-accuracy' error model, accelerometer and gyro only (no GPS, magnetometer or
odometer), no algorithm, one run; `Sim.results(OUTDIR)` writes its CSV files. Prints one
JSON line: the seconds of `Sim.run` and of `Sim.results`, in-process.
"""

import json
import os
import sys
import time

from gnss_ins_sim.sim import imu_model, ins_sim

MOTION = (
    "ini lat (deg),ini lon (deg),ini alt (m),ini vx_body (m/s),ini vy_body (m/s),"
    "ini vz_body (m/s),ini yaw (deg),ini pitch (deg),ini roll (deg)\n"
    "50.45,30.52,180,0,0,0,0,0,0\n"
    "command type,yaw (deg),pitch (deg),roll (deg),vx_body (m/s),vy_body (m/s),"
    "vz_body (m/s),command duration (s),GPS visibility\n"
    "1,0,0,0,0,0,0,3600,0\n"
)


def main():
    out = os.path.abspath(sys.argv[1])
    os.makedirs(out, exist_ok=True)
    motion = os.path.join(out, "motion_def.csv")
    with open(motion, "w") as f:
        f.write(MOTION)
    imu = imu_model.IMU(accuracy="low-accuracy", axis=6, gps=False)
    sim = ins_sim.Sim([100.0, 10.0, 100.0], motion, ref_frame=0, imu=imu,
                      mode=None, env=None, algorithm=None)
    t0 = time.perf_counter()
    sim.run(1)
    t1 = time.perf_counter()
    sim.results(out)
    t2 = time.perf_counter()
    os.remove(motion)
    print(json.dumps({"run_s": t1 - t0, "results_s": t2 - t1}))


if __name__ == "__main__":
    main()
