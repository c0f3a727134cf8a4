"""Small Python stages: a detection filter and a pass-through (README "Writing a stage in Python").
Their tests, test_filters.py beside this file, run them through sgflow.testing.StageHarness."""
import sgflow
from sgflow import msg


class DetectionFilter(sgflow.Stage):
    """Keeps the detections with at least min_score, and of the listed classes when any are listed."""

    type = "py.detection_filter"
    inputs = {"in": sgflow.Input(msg.Detections, "detections of one frame")}
    outputs = {"out": sgflow.Output(msg.Detections, "the detections kept, same stamp and view")}
    params = {
        "min_score": sgflow.Param(0.5, "detections with a lower score are dropped", range=(0, 1)),
        "classes": sgflow.Param([], "keep only these class names (empty: every class)", of=str),
    }
    reentrant = True  # no state: several frames may be filtered at once

    def open(self, params):
        self.min_score = params["min_score"]
        self.classes = set(params["classes"])

    def process(self, ctx):
        frame = ctx.get("in")
        kept = [d for d in frame.detections
                if d.score >= self.min_score and (not self.classes or d.class_name in self.classes)]
        ctx.count("dropped", len(frame.detections) - len(kept))
        ctx.emit("out", msg.Detections(stamp_ns=frame.stamp_ns, view=frame.view, detections=kept))


class PassThrough(sgflow.Stage):
    """Forwards every message unchanged (no copy): the Python hop of `sgflow bench`."""

    type = "py.pass_through"
    inputs = {"in": sgflow.Input(sgflow.ANY, "any message")}
    outputs = {"out": sgflow.Output(sgflow.ANY, "the same message", like="in")}

    def process(self, ctx):
        ctx.emit("out", ctx.get("in"))
