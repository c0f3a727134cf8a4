"""pytest for filters.py, through the real engine: `python3 -m pytest examples/python` with the build's
Python package on PYTHONPATH (README "Writing a stage in Python")."""
import os

import pytest

import sgflow
from sgflow import msg
from sgflow.testing import StageHarness

HERE = os.path.dirname(os.path.abspath(__file__))
FILTERS = "py:" + os.path.join(HERE, "filters.py")


def detections(*pairs):
    return msg.Detections(stamp_ns=7, view=2, detections=[msg.Detection(class_name=c, score=s) for c, s in pairs])


def test_keeps_scores_at_or_above_the_threshold():
    h = StageHarness("type: py.detection_filter\nparams: {min_score: 0.5}", plugins=[FILTERS])
    h.feed("in", detections(("apple", 0.9), ("kiwi", 0.2), ("bowl", 0.5)))
    h.run()
    [out] = h.outputs("out")
    assert [d.class_name for d in out.detections] == ["apple", "bowl"]
    assert (out.stamp_ns, out.view) == (7, 2)
    assert h.run().stage("stage")["counters"]["dropped"] == 1


def test_class_list_and_every_frame_answered():
    h = StageHarness("type: py.detection_filter\nparams: {min_score: 0, classes: [kiwi]}", plugins=[FILTERS])
    for k in range(5):
        h.feed("in", detections(("apple", 0.9), ("kiwi", k / 10)))
    h.run()
    outs = h.outputs("out")
    assert len(outs) == 5
    assert all([d.class_name for d in o.detections] == ["kiwi"] for o in outs)


def test_out_of_range_parameter_is_refused():
    with pytest.raises(sgflow.ValidationError, match="min_score"):
        StageHarness("type: py.detection_filter\nparams: {min_score: 2}", plugins=[FILTERS]).run()


def test_pass_through_forwards_the_same_message():
    h = StageHarness("type: py.pass_through", plugins=[FILTERS])
    h.feed("in", msg.Text(text="hello"))
    h.run()
    assert [m.text for m in h.outputs("out")] == ["hello"]
