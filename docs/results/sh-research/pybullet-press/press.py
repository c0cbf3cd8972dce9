#!/usr/bin/env python3
"""Does a FAILED suction pick move the letter in PyBullet?

What it measures
----------------
In our rapier3d simulator a pick whose suction does not attach leaves the
scene exactly unchanged, so a deterministic agent sees the same image and
repeats the miss.  This script asks whether the same holds in PyBullet (the
paper's engine, via Ravens): a suction tip is lowered onto a letter at a point
where the project's suction rule says the pick fails, touches it, is lifted
again without attaching, and the letter's displacement after a 1 s settle is
measured.

Per trial (one letter alone on a plane):
  1. Letter spawned resting on the plane with a random yaw, settled 0.5 s
     (pose P0).
  2. A pick point is drawn uniformly within +-37.5 mm (+-14 image pixels of
     2.679 mm) of the letter's centre (its bounding-box centre).  The
     project's suction rule (host/sim/src/tabletop.rs `probe`) is evaluated
     with p.rayTestBatch: 6 x 6 downward rays over a 16 mm square centred on
     the point; the first contact is the highest hit; the pick attaches iff
     that hit is the letter and MORE than 75 % of the rays hit the letter
     within 4 mm below it.  The rays are cast against the project's own
     convex parts (host/sim/assets/hulls/NN.hulls, which have the O's hole,
     as the camera sees it), in a second PyBullet client, at pose P0.  A trial
     is kept only if the highest hit is the letter and the rule says FAIL.
     Draws continue until --trials are kept or --max-draws are used.
  3. For each tip radius: the scene is rebuilt (deterministically the same
     P0), a dynamic cylinder tip is created with its bottom 5 cm above the
     letter top, held by a JOINT_FIXED constraint to the world whose pivot is
     moved each tick with p.changeConstraint(maxForce=--max-force).  It
     descends 1 mm per tick until p.getContactPoints(tip) is non-empty
     (contact with ANY body: Ravens' suction stops on any contact; which body
     was touched first is recorded), holds for --hold-ticks (default 0:
     suction "activates", fails), rises 1 mm per tick until its bottom is at
     10 cm, and the scene then settles 1 s with the tip held there.
     --descent reach instead holds each 1 mm target until the tip is within
     0.1 mm of it (at most 48 ticks) before checking contact, as Ravens'
     movep waits for the arm to reach each pose: with the default "tick" the
     constrained tip lags its pivot by about 4.6 mm at 0.24 m/s, so it keeps
     pressing for a few ticks after contact is seen.
  4. Letter displacement P0 -> final: xy translation of its centre (mm and
     px), yaw change (deg), and the largest xy displacement of any vertex of
     the letter (mm and px: what the top-down image sees, rotation included).
     Also the deepest tip-letter penetration and the largest tip-letter
     normal force during the press and lift.
  A control row ("tip_radius_mm": 0) runs the same ticks with no tip.

Command line
------------
  python3 -m venv /tmp/pyb-venv
  /tmp/pyb-venv/bin/pip install pybullet==3.2.7 numpy
  /tmp/pyb-venv/bin/python press.py [--trials 60] [--max-draws 400]
      [--seed 0] [--letters O,R,V] [--radii-mm 8,3] [--collision hulls,vhacd,hull]
      [--max-force 200] [--hold-ticks 0] [--plane-friction 1.0]
      [--descent tick|reach] [--per-trial FILE] [--control 1]
  prints one JSON line per (collision, letter, tip radius); seeded, deterministic.

Assumptions
-----------
- Letters: Ravens kitting meshes host/sim/assets/ravens/kitting/NN.obj
  (O = 16, R = 00, V = 13) scaled (0.005, 0.005, 0.001) m per mesh unit:
  the research configs' letter_scale = 0.005 with the default
  letter_thickness_scale = 0.001 (10 cm letters, 2 cm thick).  Mass 0.1 kg,
  lateral friction 1.0, rolling friction 0.0001, local inertia = 3 x the
  inertia PyBullet computes from the collision shape (what loading Ravens'
  kitting object-template.urdf gives: inertia_scaling 3.0).
- Collision shape of the letter (--collision):
    hulls: the project's shipped convex decomposition (the same convex parts
           our rapier simulator uses), one convex hull per part (compound);
    vhacd: PyBullet's own p.vhacd decomposition of the scaled, centred mesh;
    hull:  the whole mesh as ONE convex hull - what PyBullet does when Ravens
           loads a kitting letter from its URDF (the O's hole is filled for
           collision, though the camera still sees it).
- Plane at z = 0, lateral friction --plane-friction (1.0), gravity -9.81,
  240 Hz, p.DIRECT, default solver settings.
- Tip: a dynamic cylinder, 20 mm long, mass 0.05 kg, lateral friction 1.0,
  radius --radii-mm (8 mm covers the project's 16 mm footprint; 3 mm is a
  thin one).  No UR5 arm, no Ravens suction URDF: the constraint stands in
  for a position-controlled arm.
"""

import argparse
import json
import math
import os
import sys
import tempfile

import numpy as np
import pybullet as p

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", "..", ".."))
KITTING = os.path.join(ROOT, "host", "sim", "assets", "ravens", "kitting")
HULLS = os.path.join(ROOT, "host", "sim", "assets", "hulls")
CODES = {"O": "16", "R": "00", "V": "13"}
SCALE = (0.005, 0.005, 0.001)
MASS = 0.1
FRICTION = 1.0
ROLLING = 0.0001
INERTIA_SCALING = 3.0
HZ = 240
PX_MM = 2.679
WINDOW = 0.016
GRID = 6
THRESHOLD = 0.75
TOLERANCE = 0.004
HALF_RANGE = 0.0375
TIP_LEN = 0.02
TIP_MASS = 0.05
TIP_FRICTION = 1.0
START_ABOVE = 0.05
LIFT_TO = 0.10
STEP = 0.001
PRE_SETTLE = HZ // 2
POST_SETTLE = HZ
REACH_TOL = 0.0001
REACH_CAP = 48


def parse_hulls(path):
    parts, cur = [], None
    for line in open(path):
        t = line.split()
        if not t or t[0].startswith("#"):
            continue
        if t[0] == "part":
            cur = {"v": [], "f": []}
        elif t[0] == "v":
            cur["v"].append([float(x) for x in t[1:4]])
        elif t[0] == "f":
            cur["f"].append([int(x) for x in t[1:4]])
        elif t[0] == "end":
            parts.append(cur)
            cur = None
    return parts


def parse_obj(path):
    vs, fs = [], []
    for line in open(path):
        t = line.split()
        if not t:
            continue
        if t[0] == "v":
            vs.append([float(x) for x in t[1:4]])
        elif t[0] == "f":
            fs.append([int(x.split("/")[0]) - 1 for x in t[1:]])
    return np.array(vs), fs


def write_obj(path, parts):
    """parts: list of (vertices (n,3) metres, faces 0-based); one `o` each."""
    with open(path, "w") as f:
        base = 1
        for i, (v, faces) in enumerate(parts):
            f.write(f"o part{i}\n")
            for x in v:
                f.write("v %.7f %.7f %.7f\n" % tuple(x))
            for fc in faces:
                f.write("f " + " ".join(str(base + k) for k in fc) + "\n")
            base += len(v)


def build_assets(letter, kinds, tmp):
    """Returns {kind: obj path} (metres, centred on the mesh's bounding box)
    and the letter's vertices (for the largest-vertex displacement)."""
    code = CODES[letter]
    s = np.array(SCALE)
    out = {}
    hull_parts = [
        (np.array(pt["v"]) * s, pt["f"]) for pt in parse_hulls(os.path.join(HULLS, code + ".hulls"))
    ]
    out["hulls"] = os.path.join(tmp, f"{code}-hulls.obj")
    write_obj(out["hulls"], hull_parts)
    v, faces = parse_obj(os.path.join(KITTING, code + ".obj"))
    centre = (v.min(0) + v.max(0)) / 2
    vm = (v - centre) * s
    mesh = os.path.join(tmp, f"{code}-mesh.obj")
    write_obj(mesh, [(vm, faces)])
    out["hull"] = mesh
    if "vhacd" in kinds:
        out["vhacd"] = os.path.join(tmp, f"{code}-vhacd.obj")
        cid = p.connect(p.DIRECT)
        sys.stdout.flush()
        saved = os.dup(1)
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)  # V-HACD prints its progress to stdout
            try:
                p.vhacd(mesh, out["vhacd"], os.path.join(tmp, f"{code}-vhacd.log"), physicsClientId=cid)
            finally:
                os.dup2(saved, 1)
                os.close(saved)
        p.disconnect(cid)
    return out, vm


def make_letter(obj, pos, orn, cid):
    col = p.createCollisionShape(p.GEOM_MESH, fileName=obj, physicsClientId=cid)
    b = p.createMultiBody(MASS, col, basePosition=pos, baseOrientation=orn, physicsClientId=cid)
    inertia = p.getDynamicsInfo(b, -1, physicsClientId=cid)[2]
    p.changeDynamics(
        b, -1, lateralFriction=FRICTION, rollingFriction=ROLLING,
        localInertiaDiagonal=[INERTIA_SCALING * x for x in inertia], physicsClientId=cid,
    )
    return b, len(p.getCollisionShapeData(b, -1, physicsClientId=cid))


def make_plane(friction, cid):
    col = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
    b = p.createMultiBody(0, col, physicsClientId=cid)
    p.changeDynamics(b, -1, lateralFriction=friction, physicsClientId=cid)
    return b


def scene(obj, yaw, z0, plane_friction, cid):
    p.resetSimulation(physicsClientId=cid)
    p.setGravity(0, 0, -9.81, physicsClientId=cid)
    p.setTimeStep(1.0 / HZ, physicsClientId=cid)
    plane = make_plane(plane_friction, cid)
    orn = p.getQuaternionFromEuler([0, 0, yaw])
    letter, nparts = make_letter(obj, [0, 0, z0], orn, cid)
    for _ in range(PRE_SETTLE):
        p.stepSimulation(physicsClientId=cid)
    return plane, letter, nparts


def pose(body, cid):
    pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
    return np.array(pos), orn


def yaw_of(orn):
    return p.getEulerFromQuaternion(orn)[2]


def rule(rule_cid, rule_letter, pos0, orn0, x, y):
    """The project's suction rule at world (x, y): (highest hit is the letter, attaches, fraction, top z)."""
    p.resetBasePositionAndOrientation(rule_letter, pos0, orn0, physicsClientId=rule_cid)
    starts, ends = [], []
    for i in range(GRID):
        for j in range(GRID):
            px = x + ((i + 0.5) / GRID - 0.5) * WINDOW
            py = y + ((j + 0.5) / GRID - 0.5) * WINDOW
            starts.append([px, py, 1.0])
            ends.append([px, py, -1.0])
    hits = [(h[0], h[3][2]) for h in p.rayTestBatch(starts, ends, physicsClientId=rule_cid) if h[0] >= 0]
    if not hits:
        return False, False, 0.0, 0.0
    owner, top = max(hits, key=lambda h: h[1])
    resting = sum(1 for o, z in hits if o == owner and z >= top - TOLERANCE)
    frac = resting / (GRID * GRID)
    on_letter = owner == rule_letter
    return on_letter, on_letter and frac > THRESHOLD, frac, top


def press(obj, yaw, z0, x, y, top, radius, args, cid):
    plane, letter, _ = scene(obj, yaw, z0, args.plane_friction, cid)
    pos0, orn0 = pose(letter, cid)
    info = {"first_contact": None, "descent_ticks": 0, "max_pen_mm": 0.0, "max_force_n": 0.0}
    ticks = 0
    if radius > 0:
        col = p.createCollisionShape(p.GEOM_CYLINDER, radius=radius, height=TIP_LEN, physicsClientId=cid)
        zc = top + START_ABOVE + TIP_LEN / 2
        tip = p.createMultiBody(TIP_MASS, col, basePosition=[x, y, zc], physicsClientId=cid)
        p.changeDynamics(tip, -1, lateralFriction=TIP_FRICTION, physicsClientId=cid)
        con = p.createConstraint(tip, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0], [x, y, zc],
                                 physicsClientId=cid)

        def tick(z):
            p.changeConstraint(con, jointChildPivot=[x, y, z], maxForce=args.max_force, physicsClientId=cid)
            p.stepSimulation(physicsClientId=cid)
            pts = p.getContactPoints(bodyA=tip, bodyB=letter, physicsClientId=cid)
            if pts:
                info["max_pen_mm"] = max(info["max_pen_mm"], -1000 * min(c[8] for c in pts))
                info["max_force_n"] = max(info["max_force_n"], sum(c[9] for c in pts))

        floor = TIP_LEN / 2 - 0.01  # never command the tip more than 1 cm into the table
        while zc > floor:
            zc -= STEP
            tick(zc)
            ticks += 1
            info["descent_ticks"] += 1
            if args.descent == "reach":
                # Ravens' movep: hold each 1 mm target until the tip is there.
                for _ in range(REACH_CAP - 1):
                    if abs(pose(tip, cid)[0][2] - zc) < REACH_TOL:
                        break
                    tick(zc)
                    ticks += 1
            pts = p.getContactPoints(bodyA=tip, physicsClientId=cid)
            if pts:
                info["first_contact"] = "letter" if any(c[2] == letter for c in pts) else "plane"
                info["lag_mm"] = 1000 * (pose(tip, cid)[0][2] - zc)
                info["contact_distance_mm"] = 1000 * min(c[8] for c in pts)
                break
        for _ in range(args.hold_ticks):
            tick(zc)
            ticks += 1
        while zc - TIP_LEN / 2 < LIFT_TO:
            zc += STEP
            tick(zc)
            ticks += 1
        for _ in range(POST_SETTLE):
            tick(zc)
        ticks += POST_SETTLE
    else:
        ticks = 0
        for _ in range(POST_SETTLE + 2 * int(round(START_ABOVE / STEP)) + 60):
            p.stepSimulation(physicsClientId=cid)
    pos1, orn1 = pose(letter, cid)
    return pos0, orn0, pos1, orn1, info


def displacement(pos0, orn0, pos1, orn1, verts):
    d = pos1[:2] - pos0[:2]
    dyaw = math.degrees((yaw_of(orn1) - yaw_of(orn0) + math.pi) % (2 * math.pi) - math.pi)
    r0 = np.array(p.getMatrixFromQuaternion(orn0)).reshape(3, 3)
    r1 = np.array(p.getMatrixFromQuaternion(orn1)).reshape(3, 3)
    w0 = verts @ r0.T + pos0
    w1 = verts @ r1.T + pos1
    vmax = float(np.max(np.linalg.norm((w1 - w0)[:, :2], axis=1)))
    dz = float(pos1[2] - pos0[2])
    return float(np.linalg.norm(d)) * 1000, dyaw, vmax * 1000, dz * 1000


def stats(xs):
    xs = np.array(xs, dtype=float)
    if len(xs) == 0:
        return None
    return {
        "median": round(float(np.median(xs)), 4),
        "p90": round(float(np.percentile(xs, 90)), 4),
        "max": round(float(np.max(xs)), 4),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=60)
    ap.add_argument("--max-draws", type=int, default=400)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--letters", default="O,R,V")
    ap.add_argument("--radii-mm", default="8,3")
    ap.add_argument("--collision", default="hulls,vhacd,hull")
    ap.add_argument("--max-force", type=float, default=200.0)
    ap.add_argument("--hold-ticks", type=int, default=0)
    ap.add_argument("--plane-friction", type=float, default=1.0)
    ap.add_argument("--descent", choices=["tick", "reach"], default="tick",
                    help="tick: the pivot moves 1 mm per tick; reach: each 1 mm target is held until the tip is within 0.1 mm (at most 48 ticks)")
    ap.add_argument("--per-trial", default="", help="also write one JSON line per trial to this file")
    ap.add_argument("--control", type=int, default=1, help="also run the no-tip control (1/0)")
    args = ap.parse_args()
    kinds = args.collision.split(",")
    radii = [float(r) / 1000 for r in args.radii_mm.split(",")]
    if args.control:
        radii.append(0.0)
    tmp = tempfile.mkdtemp(prefix="press-")
    per_trial = open(args.per_trial, "w") if args.per_trial else None
    sim = p.connect(p.DIRECT)
    rule_cid = p.connect(p.DIRECT)
    for letter in args.letters.split(","):
        objs, verts = build_assets(letter, kinds, tmp)
        z0 = -float(verts[:, 2].min())
        # Rule client: plane + the project's convex parts (what the camera sees).
        p.resetSimulation(physicsClientId=rule_cid)
        make_plane(args.plane_friction, rule_cid)
        rule_letter, _ = make_letter(objs["hulls"], [0, 0, z0], [0, 0, 0, 1], rule_cid)
        for kind in kinds:
            # Same draws for every collision kind and whichever letters are run.
            rng = np.random.RandomState(args.seed * 1000 + int(CODES[letter]))
            kept, draws, nparts = [], 0, None
            while len(kept) < args.trials and draws < args.max_draws:
                draws += 1
                yaw = rng.uniform(-math.pi, math.pi)
                dx, dy = rng.uniform(-HALF_RANGE, HALF_RANGE, size=2)
                _, letter_b, nparts = scene(objs[kind], yaw, z0, args.plane_friction, sim)
                pos0, orn0 = pose(letter_b, sim)
                x, y = pos0[0] + dx, pos0[1] + dy
                on_letter, attaches, frac, top = rule(rule_cid, rule_letter, pos0, orn0, x, y)
                if on_letter and not attaches:
                    kept.append((yaw, x, y, top, frac))
            for radius in radii:
                rows = []
                for yaw, x, y, top, frac in kept:
                    pos0, orn0, pos1, orn1, info = press(objs[kind], yaw, z0, x, y, top, radius, args, sim)
                    t, dyaw, vmax, dz = displacement(pos0, orn0, pos1, orn1, verts)
                    rows.append((t, dyaw, vmax, dz, info, frac))
                    if per_trial:
                        per_trial.write(json.dumps({
                            "collision": kind, "letter": letter, "tip_radius_mm": round(radius * 1000, 3),
                            "yaw": yaw, "x": x, "y": y, "rule_fraction": frac,
                            "translation_mm": t, "yaw_deg": dyaw, "max_vertex_shift_mm": vmax, "dz_mm": dz, **info,
                        }) + "\n")
                t = [r[0] for r in rows]
                yaw_abs = [abs(r[1]) for r in rows]
                vmax = [r[2] for r in rows]
                out = {
                    "collision": kind,
                    "collision_parts": nparts,
                    "letter": letter,
                    "tip_radius_mm": round(radius * 1000, 3),
                    "max_force_n": args.max_force,
                    "hold_ticks": args.hold_ticks,
                    "descent": args.descent,
                    "plane_friction": args.plane_friction,
                    "seed": args.seed,
                    "draws": draws,
                    "kept": len(rows),
                    "first_contact_letter": sum(1 for r in rows if r[4]["first_contact"] == "letter"),
                    "first_contact_plane": sum(1 for r in rows if r[4]["first_contact"] == "plane"),
                    "rule_fraction": stats([r[5] for r in rows]),
                    "translation_mm": stats(t),
                    "translation_px": stats([x / PX_MM for x in t]),
                    "yaw_deg_abs": stats(yaw_abs),
                    "max_vertex_shift_mm": stats(vmax),
                    "max_vertex_shift_px": stats([x / PX_MM for x in vmax]),
                    "dz_mm_abs": stats([abs(r[3]) for r in rows]),
                    "share_translation_gt_0.5px": round(float(np.mean([x / PX_MM > 0.5 for x in t])), 4) if rows else None,
                    "share_translation_gt_1px": round(float(np.mean([x / PX_MM > 1.0 for x in t])), 4) if rows else None,
                    "share_vertex_gt_0.5px": round(float(np.mean([x / PX_MM > 0.5 for x in vmax])), 4) if rows else None,
                    "share_vertex_gt_1px": round(float(np.mean([x / PX_MM > 1.0 for x in vmax])), 4) if rows else None,
                    "tip_letter_max_penetration_mm": stats([r[4]["max_pen_mm"] for r in rows]),
                    "tip_letter_max_normal_force_n": stats([r[4]["max_force_n"] for r in rows]),
                }
                print(json.dumps(out), flush=True)
    p.disconnect(sim)
    p.disconnect(rule_cid)
    return 0


if __name__ == "__main__":
    sys.exit(main())
