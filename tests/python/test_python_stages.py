"""Python stages through the engine (issue 22): contracts, load-time errors, messages as numpy views,
errors with tracebacks, the harness for Python and C++ stages, and sgflow.run() with collectors.

Run by ctest (python.pytest) with the build's package on PYTHONPATH and SGFLOW_BIN naming the CLI."""
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import sgflow
from sgflow import msg
from sgflow.testing import StageHarness

SGFLOW = os.environ.get("SGFLOW_BIN", "sgflow")

GAIN = '''
import sgflow
from sgflow import msg

class Gain(sgflow.Stage):
    """Multiplies every value by a gain."""
    type = "py.gain"
    inputs = {"in": sgflow.Input(msg.Int, "values")}
    outputs = {"out": sgflow.Output(msg.Real, "scaled values")}
    params = {"gain": sgflow.Param(2.0, "factor", range=(0, 100)),
              "mode": sgflow.Param("plain", "how", choices=["plain", "negate"])}

    def open(self, params):
        self.gain = params["gain"] * (-1 if params["mode"] == "negate" else 1)

    def process(self, ctx):
        v = ctx.get("in").value
        if v == 13:
            raise ValueError("unlucky value %d" % v)
        ctx.emit("out", msg.Real(value=v * self.gain))
'''


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def graph(tmp_path, stage_file, gain_params="{gain: 1.5}", upstream="numbers.out", count=5, cli=False):
    """counter -> py.gain -> a sink: python.collect for sgflow.run(), a JSONL writer for the CLI."""
    sink = "core.jsonl_writer\n            params: {path: out.jsonl}" if cli else "python.collect\n            params: {key: scaled}"
    return write(tmp_path, "g.yaml", f"""\
        name: pygraph
        plugins: [sgflow_core, py:{stage_file.name}]
        stages:
          numbers:
            type: core.counter
            params: {{count: {count}}}
          gain:
            type: py.gain
            params: {gain_params}
            inputs: {{in: {upstream}}}
          keep:
            type: {sink}
            inputs: {{in: gain.out}}
        """)


def validate(path):
    r = subprocess.run([SGFLOW, "validate", str(path)], capture_output=True, text=True, timeout=60)
    return r.returncode, r.stderr + r.stdout


# --- running -------------------------------------------------------------------------------------

def test_harness_runs_a_python_stage(tmp_path):
    f = write(tmp_path, "stages.py", GAIN)
    h = StageHarness("type: py.gain\nparams: {gain: 3}", plugins=["py:" + str(f)])
    for i in range(4):
        h.feed("in", msg.Int(value=i))
    assert h.run().ok
    assert [m.value for m in h.outputs("out")] == [0.0, 3.0, 6.0, 9.0]


def test_harness_runs_a_cpp_stage():
    h = StageHarness("type: core.throttle\nparams: {keep_every: 2}")
    for i in range(6):
        h.feed("in", msg.Int(value=i))
    h.run()
    assert [m.value for m in h.outputs("out")] == [0, 2, 4]
    assert any(p.endswith("libsgflow_core.so") for p in h.loaded_plugins)


def test_run_returns_statistics_and_collected_messages(tmp_path):
    g = graph(tmp_path, write(tmp_path, "stages.py", GAIN))
    r = sgflow.run(str(g), set={"gain.gain": 4, "numbers.count": 3})
    assert r.ok and r.exit_code == 0
    assert [m.value for m in r.outputs["scaled"]] == [0.0, 4.0, 8.0]
    assert r.stage("gain")["fired"] == 3 and r.stage("gain")["type"] == "py.gain"
    assert "py.gain" in r.table()


def test_choice_parameter(tmp_path):
    g = graph(tmp_path, write(tmp_path, "stages.py", GAIN), gain_params="{mode: negate}", count=2)
    assert [m.value for m in sgflow.run(str(g)).outputs["scaled"]] == [0.0, -2.0]


def test_the_cli_runs_a_graph_with_a_python_stage(tmp_path):
    write(tmp_path, "stages.py", GAIN)
    g = write(tmp_path, "cli.yaml", """\
        name: cli
        plugins: [sgflow_core, py:stages.py]
        stages:
          numbers: {type: core.counter, params: {count: 4}}
          gain: {type: py.gain, inputs: {in: numbers.out}}
          log: {type: core.jsonl_writer, params: {path: out.jsonl}, inputs: {in: gain.out}}
        """)
    r = subprocess.run([SGFLOW, "run", str(g)], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    lines = (tmp_path / "out.jsonl").read_text().splitlines()
    assert len(lines) == 4 and '"value":6' in lines[3]


def test_sgflow_plugins_lists_python_stages(tmp_path):
    f = write(tmp_path, "stages.py", GAIN)
    r = subprocess.run([SGFLOW, "plugins", "py.gain", "--plugin-path", "py:" + str(f)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "Multiplies every value" in r.stdout and "gain" in r.stdout and "sgflow.msg.Real" in r.stdout
    env = dict(os.environ, SGFLOW_PLUGIN_PATH=f"/nonexistent:py:{f}:/nonexistent2")
    r = subprocess.run([SGFLOW, "plugins", "py.gain"], capture_output=True, text=True, timeout=60, env=env)
    assert r.returncode == 0 and "Multiplies every value" in r.stdout, r.stderr
    listed = {s["type"]: s for s in sgflow.plugins(["py:" + str(f)])}
    assert listed["py.gain"]["plugin"] == "python" and listed["py.gain"]["inputs"] == [("in", "sgflow.msg.Int")]


# --- errors at load time: as precise as for C++ stages -------------------------------------------

def test_wrong_port_type_on_an_edge(tmp_path):
    f = write(tmp_path, "stages.py", GAIN)
    g = write(tmp_path, "g.yaml", f"""\
        name: t
        plugins: [sgflow_core, py:{f.name}]
        stages:
          numbers: {{type: core.counter}}
          first: {{type: py.gain, inputs: {{in: numbers.out}}}}
          second: {{type: py.gain, inputs: {{in: first.out}}}}
        """)
    rc, text = validate(g)
    assert rc == 1
    assert "g.yaml:6:" in text and "stage 'second': input 'in' expects sgflow.msg.Int but 'first.out' carries sgflow.msg.Real" in text
    with pytest.raises(sgflow.ValidationError, match="expects sgflow.msg.Int"):
        sgflow.run(str(g))


def test_unknown_parameter_with_did_you_mean(tmp_path):
    g = graph(tmp_path, write(tmp_path, "stages.py", GAIN), gain_params="{gian: 2}", cli=True)
    rc, text = validate(g)
    assert rc == 1 and "g.yaml:9:" in text and "has no parameter 'gian'; did you mean 'gain'?" in text


def test_out_of_range_and_bad_choice(tmp_path):
    g = graph(tmp_path, write(tmp_path, "stages.py", GAIN), gain_params="{gain: 500, mode: sideways}", cli=True)
    rc, text = validate(g)
    assert rc == 1 and "gain" in text and "sideways" in text and "2 problems" in text


def test_missing_process_method(tmp_path):
    f = write(tmp_path, "stages.py", """\
        import sgflow
        from sgflow import msg

        class Gain(sgflow.Stage):
            type = "py.gain"
            inputs = {"in": sgflow.Input(msg.Int)}

            def procss(self, ctx):
                pass
        """)
    rc, text = validate(graph(tmp_path, f, cli=True))
    assert rc == 1
    assert "g.yaml:2:" in text and f"{f}:4: class Gain: no process() method" in text


def test_syntax_error_names_the_python_line(tmp_path):
    f = write(tmp_path, "stages.py", """\
        import sgflow

        class Gain(sgflow.Stage:
            type = "py.gain"
        """)
    rc, text = validate(graph(tmp_path, f, cli=True))
    assert rc == 1 and f"{f}:3:" in text and "SyntaxError" in text


def test_import_error_carries_the_traceback(tmp_path):
    f = write(tmp_path, "stages.py", "import sgflow\nimport no_such_module_here\n")
    rc, text = validate(graph(tmp_path, f, cli=True))
    assert rc == 1 and "No module named 'no_such_module_here'" in text and "line 2" in text


def test_port_declared_with_a_non_message_type(tmp_path):
    f = write(tmp_path, "stages.py", """\
        import sgflow

        class Gain(sgflow.Stage):
            type = "py.gain"
            inputs = {"in": sgflow.Input(int, "values")}

            def process(self, ctx):
                pass
        """)
    rc, text = validate(graph(tmp_path, f, cli=True))
    assert rc == 1 and "class Gain: input 'in'" in text and "is not a message type" in text


def test_missing_stage_file(tmp_path):
    g = graph(tmp_path, tmp_path / "nowhere.py", cli=True)
    rc, text = validate(g)
    assert rc == 1 and "g.yaml:2:" in text and "Python stage file 'nowhere.py' not found" in text


def test_class_without_a_type(tmp_path):
    f = write(tmp_path, "stages.py", "import sgflow\nclass Gain(sgflow.Stage):\n    def process(self, ctx):\n        pass\n")
    rc, text = validate(graph(tmp_path, f, cli=True))
    assert rc == 1 and "its `type` must be a dotted lower_snake stage type name such as 'py.gain'" in text


# --- errors while running --------------------------------------------------------------------------

def test_exception_in_process_names_stage_port_sequence_and_traceback(tmp_path):
    g = graph(tmp_path, write(tmp_path, "stages.py", GAIN), count=20)
    r = sgflow.run(str(g))
    assert r.outcome == "failed" and r.exit_code == 1
    assert "stage 'gain' (py.gain) on input 'in' message sequence 13" in r.error
    assert "Traceback" in r.error and 'stages.py", line 19, in process' in r.error and "unlucky value 13" in r.error
    g = graph(tmp_path, tmp_path / "stages.py", count=20, cli=True)
    rc = subprocess.run([SGFLOW, "run", str(g)], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert rc.returncode == 1 and "unlucky value 13" in rc.stderr


def test_emit_on_a_wrong_port_or_type_is_an_error(tmp_path):
    f = write(tmp_path, "stages.py", """\
        import sgflow
        from sgflow import msg

        class Gain(sgflow.Stage):
            type = "py.gain"
            inputs = {"in": sgflow.Input(msg.Int)}
            outputs = {"out": sgflow.Output(msg.Real)}
            params = {"gain": sgflow.Param(1.0), "port": sgflow.Param("out")}

            def open(self, params):
                self.port = params["port"]

            def process(self, ctx):
                ctx.emit(self.port, msg.Int(value=1))
        """)
    r = sgflow.run(str(graph(tmp_path, f, gain_params="{}")))
    assert "emit('out'): the port carries sgflow.msg.Real, not sgflow.msg.Int" in r.error
    r = sgflow.run(str(graph(tmp_path, f, gain_params="{port: outt}")))
    assert "no output port 'outt' (outputs: out)" in r.error


# --- messages ------------------------------------------------------------------------------------

def test_input_images_are_read_only_views_without_a_copy(tmp_path):
    f = write(tmp_path, "stages.py", """\
        import sgflow
        from sgflow import msg

        class Probe(sgflow.Stage):
            type = "py.probe"
            inputs = {"in": sgflow.Input(msg.Blob)}
            outputs = {"out": sgflow.Output(msg.Text)}

            def process(self, ctx):
                m = ctx.get("in")
                a, b = m.bytes, m.bytes
                facts = [str(a.flags.writeable), str(np.shares_memory(a, b)), str(int(a.sum()))]
                try:
                    a[0] = 1
                except ValueError:
                    facts.append("array refused")
                try:
                    m.bytes = b"x"
                except AttributeError as e:
                    facts.append("field refused: " + str(e).split(":")[0])
                ctx.emit("out", msg.Text(text="|".join(facts)))

        import numpy as np
        """)
    h = StageHarness("type: py.probe", plugins=["py:" + str(f)])
    h.feed("in", msg.Blob(bytes=np.arange(1 << 22, dtype=np.uint64).astype(np.uint8)))
    h.run()
    assert h.outputs("in" if False else "out")[0].text.split("|") == [
        "False", "True", str(int((np.arange(1 << 22) % 256).sum())), "array refused", "field refused: sgflow.msg.Blob is read-only"]


def test_messages_built_in_python():
    f = msg.RgbdFrame(view=3, rgb=np.zeros(12, dtype=np.uint8), depth=[0.5, 1.5])
    f.intrinsics.width = 2  # a nested struct writes through to its message
    assert f.intrinsics.width == 2 and f.view == 3 and f.depth.dtype == np.float32
    assert list(f.depth) == [0.5, 1.5]
    d = msg.Detections(detections=[msg.Detection(class_name="kiwi", score=0.5)])
    kept = d.detections            # elements of a writable message are copies: change them, assign back
    kept[0].score = 0.75
    assert d.detections[0].score == 0.5
    d.detections = kept + [msg.Detection(class_name="lime")]
    assert [x.score for x in d.detections] == [0.75, 0.0]
    d.detections = []              # the copies taken before stay valid
    assert kept[0].class_name == "kiwi"
    assert d == d.copy() and d != msg.Detections(view=1)
    assert '"class_name":"kiwi"' in msg.Detections(detections=kept).to_json()
    with pytest.raises(TypeError, match="has no field 'colour'"):
        msg.Detection(colour="red")
    with pytest.raises(TypeError, match="Detections.detections takes a sgflow.msg.Detection"):
        msg.Detections(detections=[msg.Int(value=1)])
    assert msg.TaskPlan(code=msg.PlanStatus.kUnsolvable).code == msg.PlanStatus.kUnsolvable


def test_every_schema_type_has_a_python_class():
    import re
    root = os.path.join(os.path.dirname(__file__), "..", "..", "schemas", "idl")
    names = set()
    for f in os.listdir(root):
        names |= set(re.findall(r"^\s*struct\s+(\w+)", open(os.path.join(root, f)).read(), re.M))
    missing = [n for n in names if not hasattr(msg, n)]
    assert len(names) > 30 and not missing


def test_a_python_stage_is_reentrant_when_it_says_so(tmp_path):
    f = write(tmp_path, "stages.py", """\
        import threading, time
        import sgflow
        from sgflow import msg

        class Slow(sgflow.Stage):
            type = "py.gain"
            inputs = {"in": sgflow.Input(msg.Int)}
            outputs = {"out": sgflow.Output(msg.Real)}
            params = {"gain": sgflow.Param(1.0)}
            reentrant = True
            active = 0
            peak = 0
            lock = threading.Lock()

            def process(self, ctx):
                cls = type(self)
                with cls.lock:
                    cls.active += 1
                    cls.peak = max(cls.peak, cls.active)
                time.sleep(0.01)  # releases the GIL, as numpy and OpenCV calls do
                with cls.lock:
                    cls.active -= 1
                ctx.emit("out", msg.Real(value=cls.peak))
        """)
    r = sgflow.run(str(graph(tmp_path, f, gain_params="{}", count=16)), threads=4)
    assert r.ok and max(m.value for m in r.outputs["scaled"]) >= 2


def test_a_python_source_ends_its_stream_with_stop(tmp_path):
    f = write(tmp_path, "source.py", """\
        import sys
        import sgflow
        from sgflow import msg

        class Countdown(sgflow.Stage):
            \"\"\"Emits start, start-1, ..., 1, then ends.\"\"\"
            type = "py.countdown"
            outputs = {"out": sgflow.Output(msg.Int, "values")}
            params = {"start": sgflow.Param(int, "first value (required)")}

            def open(self, params):
                self.next = params["start"]

            def process(self, ctx):
                ctx.emit("out", msg.Int(value=self.next))
                self.next -= 1
                return sgflow.STOP if self.next == 0 else None
        """)
    g = write(tmp_path, "src.yaml", """\
        name: src
        plugins: [py:source.py]
        stages:
          count: {type: py.countdown, params: {start: 3}}
          keep: {type: python.collect, inputs: {in: count.out}}
        """)
    assert [m.value for m in sgflow.run(str(g)).outputs["keep"]] == [3, 2, 1]
    write(tmp_path, "src.yaml", "name: src\nplugins: [py:source.py]\nstages:\n  count: {type: py.countdown}\n")
    with pytest.raises(sgflow.ValidationError, match="required parameter 'start'|'start'"):
        sgflow.run(str(g))


def test_the_embedded_interpreter_is_debians(tmp_path):
    write(tmp_path, "where.py", """\
        import sys
        import sgflow
        from sgflow import msg

        class Where(sgflow.Stage):
            type = "py.where"
            outputs = {"out": sgflow.Output(msg.Text)}

            def process(self, ctx):
                import numpy
                ctx.emit("out", msg.Text(text=sys.executable + " " + numpy.__file__))
                return sgflow.STOP
        """)
    g = write(tmp_path, "w.yaml", """\
        name: w
        plugins: [sgflow_core, py:where.py]
        stages:
          w: {type: py.where}
          log: {type: core.jsonl_writer, params: {path: where.jsonl}, inputs: {in: w.out}}
        """)
    r = subprocess.run([SGFLOW, "run", str(g), "--quiet", "--no-stats"], capture_output=True, text=True, timeout=60, cwd=tmp_path,
                       env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"})
    assert r.returncode == 0, r.stderr
    assert "/usr/bin/python3 /usr/lib/python3/dist-packages/numpy" in (tmp_path / "where.jsonl").read_text()


def test_values_a_field_cannot_hold_are_refused_not_converted():
    with pytest.raises(TypeError, match="RgbdFrame.rgb takes integers, not an array of dtype float64"):
        msg.RgbdFrame(rgb=np.array([0.2, 0.9]))
    with pytest.raises(ValueError, match=r"RgbdFrame.rgb takes values in \[0, 255\]; this array holds -1 to 300"):
        msg.RgbdFrame(rgb=[300, -1])
    with pytest.raises(TypeError, match="RgbdFrame.depth takes real numbers"):
        msg.RgbdFrame(depth=None)
    with pytest.raises(TypeError, match="RgbdFrame.depth takes real numbers"):
        msg.RgbdFrame(depth=np.array([1j]))
    with pytest.raises(TypeError, match="RgbdFrame.view takes unsigned long, not int|RgbdFrame.view takes unsigned long"):
        msg.RgbdFrame(view=-1)
    with pytest.raises(TypeError, match="Detection.score takes double, not str"):
        msg.Detection(score="high")
    assert list(msg.RgbdFrame(rgb=np.array([True, False]), depth=[1, 2]).rgb) == [1, 0]


def test_a_default_outside_its_range_or_choices_is_a_load_error(tmp_path):
    f = write(tmp_path, "stages.py", """\
        import sgflow
        from sgflow import msg

        class Gain(sgflow.Stage):
            type = "py.gain"
            inputs = {"in": sgflow.Input(msg.Int)}
            params = {"gain": sgflow.Param(5.0, "factor", range=(0, 1))}

            def process(self, ctx):
                pass
        """)
    rc, text = validate(graph(tmp_path, f, gain_params="{}", cli=True))
    assert rc == 1 and "parameter 'gain': its default 5.0 is outside its range [0.0, 1.0]" in text


def test_ctrl_c_stops_a_python_stage_that_never_returns(tmp_path):
    write(tmp_path, "spin.py", """\
        import sgflow
        from sgflow import msg

        class Spin(sgflow.Stage):
            type = "py.gain"
            inputs = {"in": sgflow.Input(msg.Int)}
            outputs = {"out": sgflow.Output(msg.Real)}
            params = {"gain": sgflow.Param(1.0)}

            def process(self, ctx):
                open("spinning", "w").close()
                while True:
                    pass
        """)
    g = graph(tmp_path, tmp_path / "spin.py", count=3, cli=True)
    p = subprocess.Popen([SGFLOW, "run", str(g)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    # SIGINT once the stage spins (a fixed sleep raced a slow start on a loaded machine: the signal came
    # before the handlers were installed and killed the process outright, returncode -2).
    deadline = time.monotonic() + 60
    while not (tmp_path / "spinning").exists() and p.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert (tmp_path / "spinning").exists(), "the stage never started: " + (p.communicate(timeout=20)[1] if p.poll() is not None else "")
    p.send_signal(signal.SIGINT)
    try:
        _, err = p.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        p.kill()
        pytest.fail("sgflow run did not stop within 20 s of SIGINT")
    assert p.returncode in (1, 130) and "KeyboardInterrupt" in err, err


def test_ctrl_c_interrupts_sgflow_run_from_python(tmp_path):
    write(tmp_path, "slow.py", """\
        import time
        import sgflow
        from sgflow import msg

        class Slow(sgflow.Stage):
            type = "py.gain"
            inputs = {"in": sgflow.Input(msg.Int)}
            outputs = {"out": sgflow.Output(msg.Real)}
            params = {"gain": sgflow.Param(1.0)}

            def process(self, ctx):
                time.sleep(0.01)
                ctx.emit("out", msg.Real(value=1))
        """)
    g = graph(tmp_path, tmp_path / "slow.py", count=100000)
    script = write(tmp_path, "drive.py", f"""\
        import sgflow
        r = sgflow.run({str(g)!r})
        print("outcome", r.outcome, r.exit_code, len(r.outputs.get("scaled", [])))
        """)
    p = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    time.sleep(2.5)
    p.send_signal(signal.SIGINT)
    try:
        out, err = p.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        p.kill()
        pytest.fail("sgflow.run did not stop within 30 s of SIGINT")
    assert p.returncode == 0, err
    words = out.split()
    assert words[:3] == ["outcome", "interrupted", "130"] and 0 < int(words[3]) < 100000, out
