#!/usr/bin/env python3
"""Where the drawer's scripted task grasps (`take_target`) close, per episode of a task dataset
(`runs/NAME/data/task-*.npz`): at the first step whose gripper command closes (a6 below -0.5) the
end-effector's offset from the target's centre (x, y, z, m) and the finger opening, then for the
successful and the failed episodes apart the mean, std and 10/50/90th percentiles of each offset
and how many closed more than 2 cm above the centre or more than 1 cm off it in y; then the
offset in y at the first step within 5 cm above the target's centre and how many steps after
the close the script first commands a lift (a2 above 0.5), as `scripts/policy_grasps.py` gives
them for a learned policy's rollouts. Reads the
`.npz` with the standard library only (the dataset's float32 arrays, little-endian).

    python3 scripts/task_grasps.py runs/drawer_state/data/task-*.npz
"""
import ast
import json
import statistics as st
import struct
import sys
import zipfile


def load(npz):
    """The arrays of `npz` as (shape, flat list) by name."""
    out = {}
    with zipfile.ZipFile(npz) as z:
        for name in z.namelist():
            raw = z.read(name)
            assert raw[:6] == b"\x93NUMPY", f"{npz}: {name} is not an .npy array"
            major = raw[6]
            if major == 1:
                (hlen,), start = struct.unpack("<H", raw[8:10]), 10
            else:
                (hlen,), start = struct.unpack("<I", raw[8:12]), 12
            header = ast.literal_eval(raw[start:start + hlen].decode("latin1"))
            assert not header["fortran_order"], f"{npz}: {name} is in Fortran order"
            shape, data = tuple(header["shape"]), raw[start + hlen:]
            n = 1
            for d in shape:
                n *= d
            code = {"<f4": "f", "<f8": "d", "<i8": "q", "|u1": "B", "<u1": "B"}[header["descr"]]
            size = struct.calcsize(code)
            out[name[:-4]] = (shape, list(struct.unpack(f"<{n}{code}", data[:n * size])))
    return out


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


def transitions(path):
    """The arrays of a dataset as flat lists: (arrays by name, observation layout, observation
    width, observations, action width, actions, each transition's observation row)."""
    d = load(path)
    layout = json.loads(bytes(d["metadata"][1]).decode())["observation_layout"]
    (_, width), obs = d["observations"]
    (_, adim), act = d["actions"]
    return d, layout, width, obs, adim, act, d["obs_index"][1]


def main(path):
    d, layout, width, obs, adim, act, obs_index = transitions(path)
    starts, lengths, success = d["episode_starts"][1], d["episode_lengths"][1], d["episode_success"][1]
    col = {k: layout.index(k) for k in ("ee_x", "ee_y", "ee_z", "finger_opening", "target_x", "target_y", "target_z")}
    rows = {1: [], 0: []}
    never = 0
    for s, l, ok in zip(starts, lengths, success):
        t = next((t for t in range(s, s + l) if act[t * adim + 6] < -0.5), None)
        if t is None:
            never += 1
            continue
        o = obs[obs_index[t] * width:(obs_index[t] + 1) * width]
        off = lambda u, a: obs[obs_index[u] * width + col["ee_" + a]] - obs[obs_index[u] * width + col["target_" + a]]
        dy5 = next((off(u, "y") for u in range(s, s + l) if off(u, "z") < 0.05), off(t, "y"))
        lift = next((u - t for u in range(t, s + l) if act[u * adim + 2] > 0.5), s + l - t)
        rows[ok].append([o[col["ee_" + a]] - o[col["target_" + a]] for a in "xyz"] + [o[col["finger_opening"]], dy5, lift])
    print(f"{path}: {len(starts)} episodes, {sum(success)} successful; {never} never close")
    for ok, name in ((1, "successful"), (0, "failed")):
        r = rows[ok]
        if not r:
            continue
        print(f"{name}: {len(r)} episodes; at the close, offset from the target's centre (m) and finger opening:")
        for k, lab in enumerate(["dx", "dy", "dz", "opening", "dy at 5 cm above", "steps to the lift"]):
            xs = [x[k] for x in r]
            print(f"  {lab:17} mean {st.mean(xs):+.4f} std {st.pstdev(xs):.4f}  p10/50/90 {pct(xs, 0.1):+.3f} {pct(xs, 0.5):+.3f} {pct(xs, 0.9):+.3f}")
        high = sum(x[2] > 0.02 for x in r) / len(r)
        side = sum(abs(x[1]) > 0.01 for x in r) / len(r)
        print(f"  closed more than 2 cm above the centre: {high:.2f}; more than 1 cm off in y: {side:.2f}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
