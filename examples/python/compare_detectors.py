"""Drives an evaluation from Python with sgflow.run(): the C++ detector.segment and the Python
py.palette_segment (tabletop_detector.py) on the same rendered views, scored against the simulator's
instance masks. Run from the repository root with the build's package on PYTHONPATH:

    PYTHONPATH=build/lib/sgflow/python python3 examples/python/compare_detectors.py [--seeds 1 2 3]

Each scene of the tabletop world is rendered from a seeded random configuration (sim.tabletop
randomize: true) per seed. A detection is correct when its class is the class of the instance that
covers most of its box in the simulator's instance mask (the judge reads the mask itself, never the
detector's own `truth` field) and no earlier detection of the view was matched to that instance (one to
one: the other fragments of an object are false positives); recall counts the instances with at least min_pixels visible pixels in a view.
Neither detector was tuned on these episodes (the Python one was written once, against the palette file).
"""
import argparse
import os
import statistics
import tempfile

import numpy as np

import sgflow

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
SCENES = ["task1_stack", "task2_fruit_bowl", "task3_microwave", "task4_tower", "task5_bowl_next_to_box"]
DETECTORS = {
    "detector.segment (C++)": "detector.segment",
    "py.palette_segment (Python)": "py.palette_segment",
}

GRAPH = """\
name: compare_detectors
plugins: [py:{detector_file}, sgflow_sim_tabletop, sgflow_detector]
stages:
  world:
    type: sim.tabletop
    params: {{scene: {scene}, views: 8, seed: {seed}, randomize: true}}
  detect:
    type: {detector}
    params: {{palette: {palette}}}
    inputs: {{frames: world.frames}}
  frames: {{type: python.collect, inputs: {{in: world.frames}}}}
  detections: {{type: python.collect, inputs: {{in: detect.detections}}}}
"""


def instance_under(frame, box):
    """The simulator instance covering most pixels of `box`, read from the frame's own instance mask
    (not from the detection's `truth` field, which the detector under test fills in), or None."""
    k = frame.intrinsics
    mask = frame.instance_mask.reshape(k.height, k.width)
    x0, y0 = max(int(box.x), 0), max(int(box.y), 0)
    ids = mask[y0:int(box.y + box.height), x0:int(box.x + box.width)].ravel()
    ids = ids[ids > 0]
    return frame.instance_names[int(np.bincount(ids).argmax()) - 1] if ids.size else None


def score(frames, detections, min_pixels=60):
    correct = total = found = visible = 0
    for frame, dets in zip(frames, detections):
        classes = dict(zip(frame.instance_names, frame.instance_classes))
        seen = {n for n, p in zip(frame.instance_names, frame.instance_pixels) if p >= min_pixels}
        hits = set()
        for d in dets.detections:
            total += 1
            truth = instance_under(frame, d.box)
            # One-to-one: the first correct detection of an instance counts; its other fragments are
            # false positives.
            if truth and classes.get(truth) == d.class_name and truth not in hits:
                correct += 1
                hits.add(truth)
        visible += len(seen)
        found += len(hits & seen)
    return correct, total, found, visible


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    # Seeds 1-3 (and task 2 at seed 1) were looked at while writing tabletop_detector.py; 4-8 were not.
    ap.add_argument("--seeds", type=int, nargs="+", default=[4, 5, 6, 7, 8])
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        print(f"{'detector':30} {'precision':>18} {'recall':>18} {'detections':>10} {'ms/view':>8}")
        for label, detector in DETECTORS.items():
            per_seed = []
            for seed in args.seeds:
                c = t = f = v = 0
                ms = []
                for scene in SCENES:
                    path = os.path.join(tmp, f"{scene}.yaml")
                    with open(path, "w") as out:
                        out.write(GRAPH.format(detector_file=os.path.join(HERE, "tabletop_detector.py"), detector=detector, seed=seed,
                                               scene=os.path.join(ROOT, "examples/scenes/tabletop", scene + ".yaml"),
                                               palette=os.path.join(ROOT, "examples/models/tabletop_palette.yaml")))
                    r = sgflow.run(path, threads=2)
                    if not r.ok:
                        raise SystemExit(f"{scene}: {r.error}")
                    got = score(r.outputs["frames"], r.outputs["detections"])
                    c, t, f, v = c + got[0], t + got[1], f + got[2], v + got[3]
                    ms.append(r.stage("detect")["p50_us"] / 1000)
                per_seed.append((c / max(t, 1), f / max(v, 1), t, statistics.median(ms)))
            p = [s[0] for s in per_seed]
            rc = [s[1] for s in per_seed]
            spread = (lambda xs: statistics.stdev(xs) if len(xs) > 1 else 0.0)
            print(f"{label:30} {statistics.mean(p):9.3f} +- {spread(p):.3f} {statistics.mean(rc):9.3f} +- {spread(rc):.3f} "
                  f"{statistics.mean(s[2] for s in per_seed):10.1f} {statistics.mean(s[3] for s in per_seed):8.1f}")
        print(f"({len(SCENES)} scenes x 8 views per seed; seeds {args.seeds}; mean +- standard deviation over seeds)")


if __name__ == "__main__":
    main()
