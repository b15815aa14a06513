#!/usr/bin/env python3
"""World joint positions of a BVH file by the third-party reader `bvhio`, as JSON:
{"joints": [...], "frames": [[[x, y, z], ...], ...]} in file units.  bvh_positions.py FILE"""
import json, sys
import bvhio

root = bvhio.readAsHierarchy(sys.argv[1])
joints = [j for j, _, _ in root.layout()]
count = len(root.Keyframes)
frames = []
for f in range(count):
    root.loadPose(f)
    frames.append([[float(c) for c in j.PositionWorld] for j in joints])
print(json.dumps({"joints": [j.Name for j in joints], "frames": frames}))
