#!/usr/bin/env python3
"""The peer of `geolab bench collide --mixed`: plain conservative advancement on FCL's
exact mesh distance (python-fcl), on the very bodies geolab searched.

Plain CA: at time t, FCL's distance d between the two meshes (OBBRSS trees, exact);
contact when d < tolerance, else t += (d - tolerance/2) / mu, with the true speed bound
mu = |v1 - v2| + |w1|·r1 + |w2|·r2 (|w| bounds the angular speed, r the reach of the
mesh about what it turns about) and no per-pair work: the loop FCL's own
conservative advancement runs for meshes. The half tolerance kept in hand is geolab's
rule, so that both stop at the same contact.

    scripts/fcl_ca.py                       # runs geolab's set, then this peer, one table
    scripts/fcl_ca.py --geolab target/release/geolab --repeats 20 --rounds 3

Needs python-fcl and numpy from the Python package index (`pip install python-fcl
numpy`); CI does not run it. geolab writes each scenario's bodies (their meshes in
the body frame, as searched) and motions with `--export DIR`; this script reads them,
times the loop (not the trees' build), and alternates rounds of geolab and FCL so
that both see the same machine.
"""

import argparse
import csv
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

try:
    import fcl
    import numpy as np
except ImportError as e:  # pragma: no cover - a setup message
    sys.exit(f"scripts/fcl_ca.py needs python-fcl and numpy: pip install python-fcl numpy ({e})")


def read_obj(path):
    """Vertices (n, 3) and triangles (m, 3, 0-based) of an OBJ geolab wrote."""
    verts, tris = [], []
    for line in Path(path).read_text().splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            verts.append([float(x) for x in parts[1:4]])
        elif parts[0] == "f":
            idx = [int(p.split("/")[0]) - 1 for p in parts[1:]]
            for k in range(1, len(idx) - 1):
                tris.append([idx[0], idx[k], idx[k + 1]])
    return np.array(verts, dtype=np.float64), np.array(tris, dtype=np.int32)


def axis_angle(w, t):
    """exp([w]x t) by Rodrigues' formula."""
    w = np.asarray(w, dtype=np.float64)
    speed = np.linalg.norm(w)
    angle = speed * t
    if angle == 0.0:
        return np.eye(3)
    k = w / speed
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * (kx @ kx)


def euler_xyz(a):
    """Rx(a.x)·Ry(a.y)·Rz(a.z), as geolab's `euler_xyz`."""
    cx, sx = math.cos(a[0]), math.sin(a[0])
    cy, sy = math.cos(a[1]), math.sin(a[1])
    cz, sz = math.cos(a[2]), math.sin(a[2])
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rx @ ry @ rz


def pose(body, t):
    """World from body at t: (R, T), as geolab's `BodyMotion::world_from_body`."""
    r0 = np.array(body["orientation"])
    p = np.array(body["position"])
    v = np.array(body["velocity"])
    w = np.array(body["angular_velocity"])
    c = np.array(body["center_of_mass"])
    if body["model"] == "lab-euler":
        return r0 @ euler_xyz(w * t), p + v * t
    if body["model"] != "rigid":
        raise SystemExit(f"motion {body['model']} is not reproduced here (rigid, lab-euler)")
    rot = axis_angle(w, t) @ r0
    center = p + r0 @ c + v * t
    return rot, center - rot @ c


def plain_ca(scene, objects, bodies):
    """One search: (toi or None, iterations)."""
    tol, horizon = scene["tolerance"], scene["horizon"]
    mu = (np.linalg.norm(np.array(bodies[0]["velocity"]) - np.array(bodies[1]["velocity"]))
          + bodies[0]["angular_speed_bound"] * bodies[0]["radius_about_pivot"]
          + bodies[1]["angular_speed_bound"] * bodies[1]["radius_about_pivot"])
    request = fcl.DistanceRequest(enable_nearest_points=False)
    t, iterations = 0.0, 0
    while iterations < scene["max_iterations"]:
        iterations += 1
        for obj, body in zip(objects, bodies):
            rot, trans = pose(body, t)
            obj.setTransform(fcl.Transform(rot, trans))
        d = fcl.distance(objects[0], objects[1], request, fcl.DistanceResult())
        if d < tol:
            return t, iterations
        if mu <= 0.0:
            return None, iterations
        t += max(d - 0.5 * tol, 0.5 * d) / mu
        if t > horizon:
            return None, iterations
    return None, iterations


def load_scene(folder):
    scene = json.loads((folder / "scene.json").read_text())
    objects = []
    for k, body in enumerate(scene["bodies"]):
        verts, tris = read_obj(folder / body["mesh"])
        model = fcl.BVHModel()
        model.beginModel(len(verts), len(tris))
        model.addSubModel(verts, tris)
        model.endModel()
        objects.append(fcl.CollisionObject(model, fcl.Transform()))
    return scene, objects


def time_fcl(folder, repeats):
    scene, objects = load_scene(folder)
    samples, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = plain_ca(scene, objects, scene["bodies"])
        samples.append(time.perf_counter() - start)
    samples.sort()
    return result, samples[len(samples) // 2]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--geolab", default="target/release/geolab", help="the geolab binary")
    parser.add_argument("--meshes", default="../shared/meshes", help="the shared meshes folder")
    parser.add_argument("--repeats", type=int, default=10, help="timed searches per round")
    parser.add_argument("--rounds", type=int, default=3, help="alternated rounds of both")
    args = parser.parse_args()
    geolab_ms, fcl_ms, geolab_rows, fcl_rows = {}, {}, {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        export, table = Path(tmp) / "scenes", Path(tmp) / "geolab.csv"
        for round_ in range(args.rounds):
            subprocess.run([args.geolab, "bench", "collide", "--mixed", "--meshes", args.meshes,
                            "--repeats", str(args.repeats), "--export", str(export),
                            "--out", str(table)], check=True, stdout=subprocess.DEVNULL)
            for row in csv.DictReader(table.open()):
                geolab_rows[row["scenario"]] = row
                geolab_ms.setdefault(row["scenario"], []).append(float(row["median_secs"]) * 1e3)
            for folder in sorted(p for p in export.iterdir() if p.is_dir()):
                (toi, iterations), secs = time_fcl(folder, args.repeats)
                fcl_rows[folder.name] = (toi, iterations)
                fcl_ms.setdefault(folder.name, []).append(secs * 1e3)
            print(f"round {round_ + 1} of {args.rounds} done", file=sys.stderr)
    median = lambda v: sorted(v)[len(v) // 2]
    print("scenario,geolab_toi,geolab_iterations,geolab_ms,fcl_toi,fcl_iterations,fcl_ms,speedup")
    ratios = []
    for name, row in geolab_rows.items():
        if name not in fcl_rows:
            continue
        toi, iterations = fcl_rows[name]
        g, f = median(geolab_ms[name]), median(fcl_ms[name])
        ratios.append(f / g)
        shown = "" if toi is None else f"{toi:.6f}"
        print(f"{name},{row['toi']},{row['iterations']},{g:.3f},{shown},{iterations},{f:.3f},{f / g:.2f}")
    if ratios:
        print(f"# median speedup {median(ratios):.2f}x, least {min(ratios):.2f}x", file=sys.stderr)


if __name__ == "__main__":
    main()
