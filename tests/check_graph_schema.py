#!/usr/bin/env python3
"""Every graph file validates against schemas/pipeline.schema.json and points editors at it."""
import pathlib
import sys

try:
    import jsonschema
    import yaml
except ImportError as e:  # CTest treats exit code 77 as skipped
    print(f"skipped: {e} (apt-get install python3-jsonschema python3-yaml)")
    sys.exit(77)

root = pathlib.Path(__file__).resolve().parent.parent
schema = yaml.safe_load((root / "schemas" / "pipeline.schema.json").read_text())
validator = jsonschema.Draft202012Validator(schema)
files = sorted((root / "graphs").glob("*.yaml")) + [root / "plugins" / "template" / "graph.yaml"]
failed = 0
for f in files:
    text = f.read_text()
    first = text.splitlines()[0] if text else ""
    if not first.startswith("# yaml-language-server: $schema=") or not first.endswith("schemas/pipeline.schema.json"):
        print(f"{f}: first line must be '# yaml-language-server: $schema=<relative path>/schemas/pipeline.schema.json'")
        failed += 1
    target = (f.parent / first.split("$schema=", 1)[-1]).resolve()
    if target != (root / "schemas" / "pipeline.schema.json"):
        print(f"{f}: $schema points to {target}, not the repository's schema")
        failed += 1
    for error in validator.iter_errors(yaml.safe_load(text)):
        print(f"{f}: {'/'.join(map(str, error.path))}: {error.message}")
        failed += 1
# The schema must also reject what the engine rejects structurally.
bad = {"stages": {"n": {"type": "core.counter", "parms": {}}}}
if validator.is_valid(bad):
    print("schema accepts an unknown stage key")
    failed += 1
print(f"{len(files)} graph files checked, {failed} problems")
sys.exit(1 if failed else 0)
