#!/usr/bin/python3
"""Identity and place stability of a memory made from a static sequence without labels.

  revisit_stability.py MEMORY_DB DATASET_DIR

Reads the memory's confirmed objects, its per-frame observations (frame_observations) and box
history (object_history) with the standard sqlite3 module, and the camera's viewing directions
from DATASET_DIR/associations.txt (TUM: `rgb_ts rgb depth_ts depth gt_ts tx ty tz qx qy qz qw`).
A frame is a *revisit* when its optical axis is within 5 degrees of a frame at least 10 frames
earlier (the camera looks where it has looked before). Prints:
  - confirmed objects, and how many were first seen in a revisit frame (id growth after the
    first pass: the same place seen again should make no new object);
  - per object, its visits (runs of observations with gaps of at most 3 frames) and the
    distance its box centre moved from the end of one visit to the end of the next: median,
    90th percentile and maximum over all such pairs.
"""
import math
import sqlite3
import statistics
import sys


def main():
    db = sqlite3.connect(sys.argv[1])
    rows = [l.split() for l in open(sys.argv[2] + "/associations.txt") if not l.startswith("#")]
    axes = []
    for r in rows:
        qx, qy, qz, qw = map(float, r[8:12])
        axes.append((2 * (qx * qz + qw * qy), 2 * (qy * qz - qw * qx), 1 - 2 * (qx * qx + qy * qy)))

    def angle(a, b):
        return math.degrees(math.acos(max(-1.0, min(1.0, sum(p * q for p, q in zip(a, b))))))

    revisit = [any(angle(a, axes[j]) <= 5.0 for j in range(0, i - 10)) for i, a in enumerate(axes)]
    confirmed = dict(db.execute(
        "SELECT object_id, first_seen_frame FROM object_details WHERE status = 'confirmed'"))
    seen = {}
    for f, o in db.execute("SELECT frame_id, object_id FROM frame_observations"):
        seen.setdefault(o, set()).add(f)
    history = {}
    for o, f, v in db.execute(
            "SELECT object_id, frame_id, value FROM object_history WHERE field = 'box' "
            "ORDER BY stamp_ns"):
        b = list(map(float, v.split()))
        history.setdefault(o, []).append((f, [(b[i] + b[i + 3]) / 2 for i in range(3)]))

    def centre_at(o, frame):
        c = None
        for f, v in history.get(o, []):
            if f <= frame:
                c = v
        return c

    moves, revisited = [], 0
    for o in confirmed:
        frames = sorted(seen.get(o, []))
        if not frames:
            continue
        visits = [[frames[0], frames[0]]]
        for f in frames[1:]:
            if f - visits[-1][1] <= 3:
                visits[-1][1] = f
            else:
                visits.append([f, f])
        if len(visits) < 2:
            continue
        revisited += 1
        ends = [centre_at(o, v[1]) for v in visits]
        moves += [math.dist(a, b) for a, b in zip(ends, ends[1:]) if a and b]
    new_in_revisits = sum(1 for f in confirmed.values() if f < len(revisit) and revisit[f])
    print(f"frames {len(axes)} ({sum(revisit)} revisit frames), confirmed objects "
          f"{len(confirmed)}, first seen in a revisit frame {new_in_revisits}, "
          f"seen in two visits or more {revisited}")
    if moves:
        moves.sort()
        print(f"box centre moves between visits: {len(moves)} pairs, median "
              f"{100 * statistics.median(moves):.1f} cm, p90 "
              f"{100 * moves[int(0.9 * (len(moves) - 1))]:.1f} cm, max {100 * moves[-1]:.1f} cm")


if __name__ == "__main__":
    main()
