"""sgflow from Python: stages written in Python, message types, the stage harness and graph runs.

A Python stage is a class deriving from sgflow.Stage that declares its contract in class attributes:

    import sgflow
    from sgflow import msg

    class Gain(sgflow.Stage):
        \"\"\"Multiplies every value by a gain.\"\"\"
        type = "py.gain"
        inputs = {"in": sgflow.Input(msg.Real, "values")}
        outputs = {"out": sgflow.Output(msg.Real, "scaled values")}
        params = {"gain": sgflow.Param(2.0, "factor", range=(0, 100))}

        def open(self, params):
            self.gain = params["gain"]

        def process(self, ctx):
            ctx.emit("out", msg.Real(value=ctx.get("in").value * self.gain))

A graph loads the file with `plugins: [py:my_stages.py]` (relative to the graph file); the engine then
validates the stage's edges and parameters from that contract exactly as for a C++ stage. See the
README section "Writing a stage in Python".
"""
from sgflow._sgflow import msg, run, plugins, Context, Params, RunResult, ValidationError  # noqa: F401
from sgflow._contract import Stage, Input, Output, Param, ANY, STOP, WAIT, LoadError  # noqa: F401

__all__ = ["msg", "run", "plugins", "Context", "Params", "RunResult", "ValidationError", "Stage", "Input", "Output", "Param", "ANY",
           "STOP", "WAIT", "LoadError", "testing"]
