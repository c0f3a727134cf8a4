"""sgflow.testing: the stage harness from pytest.

    from sgflow import msg
    from sgflow.testing import StageHarness

    def test_gain():
        h = StageHarness('''
          type: py.gain
          params: {gain: 3}
        ''', plugins=["py:my_stages.py"])
        for v in (1.0, 2.0):
            h.feed("in", msg.Real(value=v))
        h.run()
        assert [m.value for m in h.outputs("out")] == [3.0, 6.0]

The harness runs the one stage through the real engine, deterministically (C++ stages too: give no
plugins and the build's plugin directory is searched for the type, as sgflow::testing::StageHarness does).
"""
from sgflow._sgflow import StageHarness  # noqa: F401

__all__ = ["StageHarness"]
