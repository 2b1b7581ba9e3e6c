#!/usr/bin/env python3
"""Writes a small envrecon dataset by hand: the worked example of docs/dataset.md.

One station, three scan lines of a scanner in the 100 deg / 1 deg mode (101
beams, mm units) looking at a wall 2 m ahead, tilted 0, 1 and 2 deg.
Usage: make_dataset.py OUTPUT_DIR
"""
import json
import math
import os
import sys

out = sys.argv[1]
os.makedirs(os.path.join(out, "scans"), exist_ok=True)

fov, res = math.radians(100), math.radians(1)
beams = round(fov / res) + 1                 # 101
period = 1 / 75                              # 13.33 ms mirror revolution
lines = []
for k, tilt_deg in enumerate([0.0, 1.0, 2.0]):
    tilt = math.radians(tilt_deg)
    raw = []
    for j in range(beams):
        a = -fov / 2 + j * res               # beam angle, 0 = straight ahead
        r = 2.0 / (math.cos(a) * math.cos(tilt))  # range to the wall x = 2 m
        mm = round(r * 1000)
        raw.append(mm if mm < 8183 else 8183)  # 8183: beyond the mm-mode maximum
    t = k * 0.2                              # a line every 0.2 s (stop and go)
    lines.append(f"{k} {t} {tilt} {tilt} {tilt} {beams} " + " ".join(map(str, raw)))

with open(os.path.join(out, "scans", "front.scan"), "w") as f:
    f.write("envrecon-scan 1\n")
    f.write("# index t_s tilt_commanded_rad tilt_measured_start_rad tilt_measured_end_rad count raw[count]\n")
    f.write("\n".join(lines) + "\n")

identity = {"translation_m": [0, 0, 0], "rotation_xyzw": [0, 0, 0, 1]}
manifest = {
    "format": "envrecon-dataset",
    "version": 1,
    "created_by": "docs/examples/make_dataset.py",
    "rig": {
        "scanner": {"model": "LMS200", "fov_rad": fov, "resolution_rad": res,
                    "start_angle_rad": -fov / 2, "beams": beams, "range_units": "mm",
                    "range_bits": 13, "revolution_period_s": period, "interlace": 1},
        "tilt": {"axis_in_tilt": [0, 1, 0],
                 "robot_from_tilt": {"translation_m": [0, 0, 0.5], "rotation_xyzw": [0, 0, 0, 1]},
                 "tilt_from_scanner": identity,
                 "step_rad": math.radians(0.09)},
    },
    "stations": [{"name": "front", "world_from_robot": identity, "pose_source": "manual",
                  "scans": "scans/front.scan", "lines": len(lines)}],
    "images": [],
}
with open(os.path.join(out, "manifest.json"), "w") as f:
    json.dump(manifest, f, indent=2)
