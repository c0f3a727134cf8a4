"""A tabletop detector written in Python with OpenCV and numpy: the same ports as detector.segment, so
graphs/tabletop_perception_python.yaml swaps it in for the C++ stage.

It is deliberately simpler than detector.segment (stages/detector/README.md):
  1. depth -> points in the base frame; foreground = points above the table (z > plane_z + min_height);
  2. every foreground pixel takes the family of the palette colour nearest its own (chromaticity and
     brightness); a family is the palette colours of similar chromaticity (the greys, the reds, ...);
  3. connected components of each family (OpenCV) are the segments; tiny ones are dropped;
  4. among the classes of that family, the one whose size best fits the segment's observed 3D extent
     and whose colour is nearest the segment's median colour wins, and score = exp(-cost).
It has no depth-discontinuity splitting, so two touching objects of one colour become one detection.
"""
import math

import cv2
import numpy as np
import yaml

import sgflow
from sgflow import msg


def quaternion_matrix(q):
    w, x, y, z = q.w, q.x, q.y, q.z
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def chroma(rgb):
    """(r, g) / (r + g + b) and brightness of linear colours, rows of an (n, 3) array."""
    total = rgb.sum(axis=-1, keepdims=True) + 1e-6
    return np.concatenate([rgb[..., :2] / total, total / 3.0], axis=-1)


class PaletteSegment(sgflow.Stage):
    """Colour-and-depth segmentation of RGB-D views in Python (OpenCV connected components); classes from a palette file."""

    type = "py.palette_segment"
    inputs = {"frames": sgflow.Input(msg.RgbdFrame, "RGB-D frames (RGB8, depth in metres, intrinsics, camera pose in the base frame)")}
    outputs = {"detections": sgflow.Output(msg.Detections, "one list per frame: class, score, box, 3D position and extent")}
    params = {
        "palette": sgflow.Param(str, "palette file (classes with colours and sizes, as detector.segment reads), beside the graph file"),
        "plane_z": sgflow.Param(0.0, "height of the table top in the base frame, metres"),
        "min_height": sgflow.Param(0.006, "foreground starts this far above the plane, metres", range=(0.0, 0.5)),
        "min_pixels": sgflow.Param(60, "segments with fewer pixels are not reported", at_least=1),
        "brightness_weight": sgflow.Param(0.25, "weight of brightness beside chromaticity in the colour distance", at_least=0),
        "family_distance": sgflow.Param(0.08, "palette colours closer than this in chromaticity (L1) are segmented together", at_least=0),
    }

    def open(self, params):
        with open(params.input_path("palette")) as f:
            classes = yaml.safe_load(f)["classes"]
        self.names = [c["name"] for c in classes]
        self.sizes = np.array([c["size"] for c in classes], dtype=np.float64)
        # Every class colour as chromaticity + brightness; colours of similar chromaticity form one family,
        # segmented together (shading changes brightness, not chromaticity), and split into classes by size.
        self.colour_of, feats = [], []
        for k, c in enumerate(classes):
            for rgb in c["colors"]:
                self.colour_of.append(k)
                feats.append(rgb)
        self.colours = chroma(np.array(feats, dtype=np.float64))
        family = list(range(len(feats)))
        for a in range(len(feats)):
            for b in range(a):
                if np.abs(self.colours[a, :2] - self.colours[b, :2]).sum() < params["family_distance"]:
                    old, new = family[a], family[b]
                    family = [new if f == old else f for f in family]
        self.family = np.array(family)
        self.plane_z = params["plane_z"]
        self.min_height = params["min_height"]
        self.min_pixels = params["min_pixels"]
        self.weights = np.array([1.0, 1.0, params["brightness_weight"]])

    def process(self, ctx):
        frame = ctx.get("frames")
        k = frame.intrinsics
        h, w = k.height, k.width
        rgb = frame.rgb.reshape(h, w, 3)      # read-only views of the message's buffers: no copy
        depth = frame.depth.reshape(h, w)
        pose = frame.camera_in_base
        rot = quaternion_matrix(pose.orientation)
        t = np.array([pose.position.x, pose.position.y, pose.position.z])

        u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
        cam = np.stack([(u - k.cx) / k.fx * depth, (v - k.cy) / k.fy * depth, depth], axis=-1)
        points = cam @ rot.T + t
        fg = (depth > 0) & (points[..., 2] > self.plane_z + self.min_height)

        feats = chroma(rgb[fg].astype(np.float64) / 255.0)  # the renderer writes albedo x shading, linear
        dist = np.abs((feats[:, None, :] - self.colours[None, :, :]) * self.weights).sum(axis=-1)
        labels = np.full((h, w), -1, dtype=np.int32)
        labels[fg] = self.family[dist.argmin(axis=1)]
        seg_feats = np.zeros((h, w, 3))
        seg_feats[fg] = feats

        out = msg.Detections(stamp_ns=frame.stamp_ns, view=frame.view)
        detections = []
        names = list(frame.instance_names)
        mask = frame.instance_mask.reshape(h, w) if len(frame.instance_mask) == h * w else None
        for fam in np.unique(labels[fg]):
            count, comp, stats, _ = cv2.connectedComponentsWithStats((labels == fam).astype(np.uint8), connectivity=4)
            members = np.flatnonzero(self.family == fam)
            for c in range(1, count):
                x, y, bw, bh, area = stats[c]
                if area < self.min_pixels:
                    continue
                seg = comp == c
                p = points[seg]
                lo, hi = p.min(axis=0), p.max(axis=0)
                extent = np.array([hi[0] - lo[0], hi[1] - lo[1], hi[2] - self.plane_z])
                colour = np.median(seg_feats[seg], axis=0)
                best, cost = None, math.inf
                for m in members:
                    size = self.sizes[self.colour_of[m]]
                    # Height is seen whole; horizontal extents only as far as the view shows them.
                    fit = abs(extent[2] - size[2]) / size[2] + max(0.0, max(extent[0], extent[1]) - max(size[0], size[1]) * 1.2) / max(size[0], size[1])
                    fit += 4 * float((np.abs(colour - self.colours[m]) * self.weights).sum())
                    if fit < cost:
                        best, cost = self.colour_of[m], fit
                d = msg.Detection(box=msg.Box2(x=float(x), y=float(y), width=float(bw), height=float(bh)),
                                  class_name=self.names[best], score=float(math.exp(-cost)),
                                  position_in_base=msg.Vector3(x=float(p[:, 0].mean()), y=float(p[:, 1].mean()), z=float(p[:, 2].mean())),
                                  has_position=True,
                                  extent_min=msg.Vector3(x=float(lo[0]), y=float(lo[1]), z=float(lo[2])),
                                  extent_max=msg.Vector3(x=float(hi[0]), y=float(hi[1]), z=float(hi[2])),
                                  depth=float(np.median(depth[seg])), pixels=int(area))
                if mask is not None:
                    ids = mask[seg]
                    ids = ids[ids > 0]
                    if ids.size:
                        d.truth = names[int(np.bincount(ids).argmax()) - 1]
                detections.append(d)
        out.detections = detections
        ctx.count("detections", len(detections))
        ctx.emit("detections", out)
