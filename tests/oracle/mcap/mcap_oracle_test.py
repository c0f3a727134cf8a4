#!/usr/bin/env python3
"""sgflow's recordings against the reference TypeScript MCAP reader and writer (issue 19).

  mcap_oracle_test.py SGFLOW_BIN REPO_ROOT WORK_DIR

1. Records graphs/counter_chain.yaml and graphs/tabletop_perception.yaml (3 views) with each chunk
   compression (none, zstd, lz4; small chunks for the counter chain so it spans many), reads every file
   with read_recording.js (@mcap/core through the summary and as a CRC-checked stream, every message
   decoded by @foxglove/omgidl-serialization from the schema in the file), and compares with what
   `sgflow record info` and `sgflow record cat --full` say: the same channels, types, schemas, counts,
   and for every message its header and every field value.
2. The converse: write_recording.js writes a file with @mcap/core's writer and Foxglove's CDR
   serializer; `sgflow record info` and `record cat --full` must read back exactly what it wrote, and a
   core.replay graph must emit it with its headers (checked on that run's own recording).

Exit 0 when everything matches, 77 (ctest: skipped) when Node.js or the npm packages are missing
(.ci/setup installs them), 1 with the first difference otherwise.
"""
import json
import os
import re
import shutil
import struct
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def skip(why):
    print(f"SKIPPED: {why}")
    sys.exit(77)


def short(x, limit=300):
    text = repr(x)
    return text if len(text) <= limit else text[:limit] + f"... ({len(text)} characters)"


def fail(why):
    print(f"FAIL: {why}")
    sys.exit(1)


def run(cmd, **kw):
    p = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if p.returncode != 0:
        fail(f"{' '.join(cmd)} exited {p.returncode}:\n{p.stdout[-2000:]}\n{p.stderr[-4000:]}")
    return p.stdout


def as_float32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def same(a, b, path, floats=frozenset()):
    """a: sgflow's JSON value, b: the oracle's. Returns None or the first difference. Integers compare
    exactly (the oracle gives 64-bit ones as decimal strings); numbers exactly as doubles, except at
    the paths of float32 fields (`floats`, from the schema, array indices left out), where sgflow prints
    the float's shortest form: equal when both are the same float32."""
    if isinstance(b, str) and isinstance(a, int) and not isinstance(a, bool):
        if not b.lstrip("-").isdigit():
            return f"{path}: {short(a)} vs {short(b)}"
        b = int(b)
    if isinstance(a, dict) and isinstance(b, dict):
        if list(a.keys()) != list(b.keys()):
            return f"{path}: fields {list(a.keys())} vs {list(b.keys())}"
        for k in a:
            d = same(a[k], b[k], f"{path}.{k}", floats)
            if d:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{path}: {len(a)} elements vs {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            d = same(x, y, f"{path}[{i}]", floats)
            if d:
                return d
        return None
    if isinstance(a, bool) or isinstance(b, bool):
        return None if a is b else f"{path}: {short(a)} vs {short(b)}"
    if isinstance(a, int) and isinstance(b, int):
        return None if a == b else f"{path}: {a} vs {b}"
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        if float(a) == float(b):
            return None
        field = re.sub(r"\[\d+\]", "", path)
        if field in floats and float(b) == as_float32(b) and as_float32(a) == float(b):
            return None
        return f"{path}: {short(a)} vs {short(b)}"
    return None if a == b else f"{path}: {short(a)} vs {short(b)}"


def record_info_counts(sgflow, path):
    out = run([sgflow, "record", "info", path])
    counts = {}
    for line in out.splitlines():
        f = line.split()
        if len(f) == 7 and f[0].isdigit() and f[3].isdigit():  # id topic type messages start end bytes
            counts[f[1]] = (f[2], int(f[3]))
    return out, counts


def cat(sgflow, path, topic):
    return [json.loads(l) for l in run([sgflow, "record", "cat", path, "--channel", topic, "--full"]).splitlines() if l.strip()]


def compare_with_oracle(sgflow, path, expected_counts=None):
    lines = [json.loads(l) for l in run(["node", os.path.join(HERE, "read_recording.js"), path]).splitlines() if l.strip()]
    summary = lines[-1]["summary"]
    messages = lines[:-1]
    info, counts = record_info_counts(sgflow, path)
    for topic, n in (expected_counts or {}).items():
        if summary["counts"].get(topic, 0) != n:
            fail(f"{path}: channel {topic}: {summary['counts'].get(topic, 0)} messages, the run emitted {n}")
    if set(summary["channels"]) != set(counts):
        fail(f"{path}: channels: oracle {sorted(summary['channels'])}, sgflow {sorted(counts)}")
    total = 0
    for topic, (type_name, n) in counts.items():
        ch = summary["channels"][topic]
        if type_name == "foxglove::CompressedImage":
            total += compare_view(sgflow, path, topic, ch, n, summary, messages)
            continue
        if ch["metadata"].get("sgflow.type") != type_name or ch["encoding"] != "cdr":
            fail(f"{path}: channel {topic}: oracle sees type {ch['metadata'].get('sgflow.type')} ({ch['encoding']}), sgflow {type_name}")
        if ch["schema"] != "sgflow::edge::" + type_name.split(".", 1)[1].replace(".", "_"):
            fail(f"{path}: channel {topic}: schema {ch['schema']} for {type_name}")
        if summary["channel_counts"] is None or int(summary["channel_counts"].get(topic, -1)) != n:
            fail(f"{path}: channel {topic}: the statistics record counts {summary['channel_counts']}, sgflow {n}")
        if summary["counts"].get(topic, 0) != n:
            fail(f"{path}: channel {topic}: the oracle decoded {summary['counts'].get(topic, 0)} messages, sgflow counts {n}")
        ours = cat(sgflow, path, topic)
        theirs = [m for m in messages if m["topic"] == topic]
        if len(ours) != n or len(theirs) != n:
            fail(f"{path}: channel {topic}: record cat printed {len(ours)}, the oracle {len(theirs)}, info {n}")
        for i, (a, b) in enumerate(zip(ours, theirs)):
            v = b["value"]
            header = {"sequence": v["source_sequence"], "stamp_ns": v["stamp_ns"], "episode": v["episode"], "origin": v["origin"],
                      "edge_sequence": v["edge_sequence"]}
            floats = frozenset(summary["float_fields"].get(ch["schema"], []))
            d = (same(a["header"], header, "header") or same(a["log_time"], b["log_time"], "log_time")
                 or same(a["message"], v["message"], "message", floats) or (None if v["end_of_stream"] == 0 else "end_of_stream set")
                 or (None if int(b["publish_time"]) == int(b["log_time"]) else f"publish_time {b['publish_time']} != log_time")
                 or (None if b["sequence"] == int(v["source_sequence"]) % 2**32 else f"MCAP sequence {b['sequence']} for header sequence {v['source_sequence']}"))
            if d:
                fail(f"{path}: channel {topic}, message {i}: {d}")
        total += n
    if summary["statistics_messages"] is None or int(summary["statistics_messages"]) != total:
        fail(f"{path}: the statistics record says {summary['statistics_messages']} messages, the channels hold {total}")
    print(f"same  {os.path.basename(path)}: {len(counts)} channels, {total} messages, {summary['chunks']} chunks "
          f"({', '.join(summary['compressions'])}), every field as sgflow decodes it")
    return total


def compare_view(sgflow, path, topic, ch, n, summary, messages):
    """A Foxglove view channel: a foxglove::CompressedImage per recorded frame, as @foxglove/schemas
    defines it, whose JPEG shows the frame's RGB."""
    source = ch["metadata"].get("sgflow.view_of")
    if ch["schema"] != "foxglove::CompressedImage" or ch["encoding"] != "cdr" or source is None or topic != source + "/image":
        fail(f"{path}: view channel {topic}: schema {ch['schema']}, encoding {ch['encoding']}, view of {source}")
    ours = cat(sgflow, path, topic)
    theirs = [m for m in messages if m["topic"] == topic]
    frames = cat(sgflow, path, source)
    if not (len(ours) == len(theirs) == len(frames) == n == summary["counts"].get(topic, 0)):
        fail(f"{path}: view channel {topic}: record cat {len(ours)}, oracle {len(theirs)}, frames {len(frames)}, info {n}")
    try:
        import cv2
        import numpy
    except ImportError:
        cv2 = None
        print("note: python3-opencv is missing: the JPEG images are not compared with the frames")
    for i, (a, b, frame) in enumerate(zip(ours, theirs, frames)):
        d = (same(a["message"], b["value"], "message") or same(a["message"], b["official"], "message (official schema)")
             or same(a["log_time"], b["log_time"], "log_time") or same(a["log_time"], frame["log_time"], "log_time of the frame"))
        if d:
            fail(f"{path}: view channel {topic}, message {i}: {d}")
        m = a["message"]
        stamp = int(frame["header"]["stamp_ns"])
        if m["format"] != "jpeg" or m["timestamp"] != {"sec": stamp // 10**9, "nsec": stamp % 10**9}:
            fail(f"{path}: view channel {topic}, message {i}: format {m['format']}, timestamp {m['timestamp']} for stamp {stamp}")
        if m["frame_id"] != frame["message"]["camera_in_base"]["child"]:
            fail(f"{path}: view channel {topic}, message {i}: frame_id {m['frame_id']}")
        if cv2 is not None:
            f = frame["message"]
            w, h = f["intrinsics"]["width"], f["intrinsics"]["height"]
            bgr = cv2.imdecode(numpy.array(m["data"], dtype=numpy.uint8), cv2.IMREAD_COLOR)
            if bgr is None or bgr.shape != (h, w, 3):
                fail(f"{path}: view channel {topic}, message {i}: the data is not a {w}x{h} JPEG")
            rgb = numpy.array(f["rgb"], dtype=numpy.int16).reshape(h, w, 3)
            error = float(numpy.abs(bgr[:, :, ::-1].astype(numpy.int16) - rgb).mean())
            if error > 3.0:
                fail(f"{path}: view channel {topic}, message {i}: the JPEG differs from the frame's RGB by {error:.2f} levels on average")
            print(f"same  {os.path.basename(path)}: {topic} message {i}: {len(m['data'])}-byte JPEG of the {w}x{h} frame, "
                  f"mean error {error:.2f} levels")
    return n


def main():
    if len(sys.argv) != 4:
        print(__doc__)
        sys.exit(2)
    sgflow, repo, work = (os.path.abspath(a) for a in sys.argv[1:])
    if shutil.which("node") is None:
        skip("Node.js is not installed (.ci/setup installs nodejs and npm)")
    if not os.path.isdir(os.path.join(HERE, "node_modules", "@mcap", "core")):
        skip(f"the npm packages are not installed: run `npm ci --prefix {HERE}` (.ci/setup does)")
    os.makedirs(work, exist_ok=True)
    files = []
    for compression in ("none", "zstd", "lz4"):
        chain = os.path.join(work, f"counter_chain_{compression}.mcap")
        run([sgflow, "run", os.path.join(repo, "graphs/counter_chain.yaml"), "--quiet", "--set", "numbers.count=600",
             "--record", chain, "--record-compression", compression, "--record-chunk-bytes", "2048"], cwd=work)
        perception = os.path.join(work, f"perception_{compression}.mcap")
        run([sgflow, "run", os.path.join(repo, "graphs/tabletop_perception.yaml"), "--quiet", "--set", "world.views=3",
             "--record", perception, "--record-compression", compression], cwd=work)
        files += [chain, perception]
    # The comparison can fail: one pixel, one float32 and one 64-bit integer changed are each found.
    frame = json.loads(run([sgflow, "record", "cat", files[1], "--channel", "world.frames", "--full", "--limit", "1"]))["message"]
    for path, change in (("rgb[1000]", lambda m: m["rgb"].__setitem__(1000, (m["rgb"][1000] + 1) % 256)),
                         ("depth[5000]", lambda m: m["depth"].__setitem__(5000, as_float32(m["depth"][5000] * (1 + 1e-6) + 1e-7))),
                         ("stamp_ns", lambda m: m.__setitem__("stamp_ns", str(int(m["stamp_ns"]) + 1)))):
        changed = json.loads(json.dumps(frame))
        change(changed)
        if same(frame, changed, "message") is None:
            fail(f"the comparison does not see a changed {path}")
    # ... and integers exactly, doubles as doubles (float32 rounding only where the schema says float).
    for a, b, floats in ((33000001, "33000000", frozenset()), (16777217, 16777216, frozenset()),
                         (1.0000000001, 1.0, frozenset()), (0.1 + 2**-30, as_float32(0.1 + 2**-30), frozenset())):
        if same(a, b, "x", floats) is None:
            fail(f"the comparison takes {a!r} for {b!r}")
    if same(0.1, as_float32(0.1), "x", frozenset({"x"})) is not None:
        fail("the comparison does not take a float32 field's shortest form for its value")
    for f in files:
        expected = ({"numbers.out": 600, "double.out": 600, "every_third.out": 200} if "counter_chain" in f
                    else {"world.frames": 3, "detect.detections": 3, "unify.unified": 1})
        compare_with_oracle(sgflow, f, expected)
    # The Foxglove view: foxglove::CompressedImage channels beside the frames.
    view = os.path.join(work, "perception_foxglove.mcap")
    run([sgflow, "run", os.path.join(repo, "graphs/tabletop_perception.yaml"), "--quiet", "--set", "world.views=2",
         "--record", view, "--record-viewer", "foxglove"], cwd=work)
    compare_with_oracle(sgflow, view)

    # The converse: files written by @mcap/core, read by sgflow.
    for template in (files[0], files[1]):
        out = os.path.join(work, "written_by_mcap_core_" + os.path.basename(template))
        expected_path = out + ".expected.jsonl"
        run(["node", os.path.join(HERE, "write_recording.js"), template, out, expected_path])
        expected = [json.loads(l) for l in open(expected_path) if l.strip()]
        info, counts = record_info_counts(sgflow, out)
        if "written by @mcap/core" not in info:
            fail(f"{out}: record info does not show the writer:\n{info}")
        for topic in sorted({e["topic"] for e in expected}):
            want = [e for e in expected if e["topic"] == topic]
            got = cat(sgflow, out, topic)
            if counts.get(topic, (None, 0))[1] != len(want) or len(got) != len(want):
                fail(f"{out}: channel {topic}: wrote {len(want)}, record info {counts.get(topic)}, record cat {len(got)}")
            for i, (a, e) in enumerate(zip(got, want)):
                v = e["value"]
                header = {"sequence": v["source_sequence"], "stamp_ns": v["stamp_ns"], "episode": v["episode"], "origin": v["origin"],
                          "edge_sequence": v["edge_sequence"]}
                d = same(a["header"], header, "header") or same(a["message"], v["message"], "message")
                if d:
                    fail(f"{out}: channel {topic}, message {i}: {d}")
            # core.replay emits them with their headers: recorded again by sgflow, they are what was written.
            port = topic.replace(".", "_")
            graph = os.path.join(work, f"replay_{port}.yaml")
            with open(graph, "w") as g:
                g.write(f"name: replay_oracle\nplugins: [sgflow_core]\nstages:\n"
                        f"  r:\n    type: core.replay\n    params: {{path: '{out}', channels: [{port}={topic}], rate: max}}\n"
                        f"  sink:\n    type: core.jsonl_writer\n    params: {{path: '{graph}.jsonl'}}\n    inputs: {{in: r.{port}}}\n")
            again = os.path.join(work, f"replayed_{port}.mcap")
            run([sgflow, "run", graph, "--quiet", "--deterministic", "--record", again])
            replayed = cat(sgflow, again, f"r.{port}")
            if len(replayed) != len(want):
                fail(f"{out}: core.replay emitted {len(replayed)} messages of {topic}, the file holds {len(want)}")
            for i, (a, e) in enumerate(zip(replayed, want)):
                v = e["value"]
                header = {"sequence": v["source_sequence"], "stamp_ns": v["stamp_ns"], "episode": v["episode"]}
                got_header = {k: a["header"][k] for k in ("sequence", "stamp_ns", "episode")}
                d = same(got_header, header, "header") or same(a["message"], v["message"], "message")
                if d:
                    fail(f"{out}: replayed channel {topic}, message {i}: {d}")
            print(f"same  {os.path.basename(out)}: {topic}: {len(want)} messages written by @mcap/core, read by record cat and "
                  f"replayed by core.replay as written")
    print("mcap oracle: all recordings agree")


if __name__ == "__main__":
    main()
