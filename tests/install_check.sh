#!/usr/bin/env bash
# The installed SDK as its users meet it: installs the build with --strip into PREFIX (default: a new
# temporary folder), then checks that every installed program, library and plugin resolves all its
# shared libraries (ldd), copies the template plugin from PREFIX/share/sgflow, builds it against the
# installed package (outside the source checkout), runs its test and runs its graph with the installed
# sgflow. Prints the installed size. Used by CTest (install.strip_template) and by .ci/run.
#   bash tests/install_check.sh BUILD_DIR [PREFIX]
set -euo pipefail
build=$(cd "${1:?usage: install_check.sh BUILD_DIR [PREFIX]}" && pwd)
prefix=${2:-$(mktemp -d /tmp/sgflow-install.XXXXXX)}
rm -rf "$prefix"
mkdir -p "$prefix"
prefix=$(cd "$prefix" && pwd)
work=$(mktemp -d /tmp/sgflow-template.XXXXXX)
trap 'rm -rf "$work"' EXIT

cmake --install "$build" --prefix "$prefix" --strip >"$work/install.log"
echo "installed with --strip into $prefix: $(du -sh "$prefix" | cut -f1) ($(du -sb "$prefix" | cut -f1) bytes)"

for f in "$prefix/share/sgflow/pipeline.schema.json" "$prefix/share/sgflow/template/CMakeLists.txt" "$prefix/share/sgflow/template/graph.yaml"; do
  [[ -f $f ]] || { echo "not installed: $f"; exit 1; }
done

# Every ELF file resolves its libraries by itself: no LD_LIBRARY_PATH, and nothing loaded before it.
missing=0
checked=0
while IFS= read -r -d '' f; do
  head -c 4 "$f" | grep -q $'\x7fELF' || continue
  checked=$((checked + 1))
  if out=$(env -u LD_LIBRARY_PATH ldd "$f" 2>&1) && ! grep -q "not found" <<<"$out"; then continue; fi
  echo "$f does not resolve its libraries:"
  grep "not found" <<<"$out" || echo "$out"
  missing=1
done < <(find "$prefix/bin" "$prefix/lib" -type f -print0)
[[ $missing == 0 ]] || exit 1
plugins=$(find "$prefix/lib" -path '*/sgflow/plugins/*.so' | wc -l)
[[ $plugins -gt 0 ]] || { echo "no plugin installed under $prefix/lib/*/sgflow/plugins"; exit 1; }
echo "ldd: $checked installed programs and libraries ($plugins plugins) resolve every library"

# The template, copied from the installed share/sgflow and built against the installed package.
cp -r "$prefix/share/sgflow/template" "$work/mylab"
config=$(dirname "$(find "$prefix" -name sgflowConfig.cmake | head -n 1)")
generator=()
command -v ninja >/dev/null && generator=(-G Ninja)
cmake -S "$work/mylab" -B "$work/mylab/build" "${generator[@]}" -Dsgflow_DIR="$config" -DCMAKE_BUILD_TYPE=Release \
  "-DCMAKE_CXX_FLAGS=-Wall -Wextra -Werror" >"$work/configure.log" || { cat "$work/configure.log"; exit 1; }
cmake --build "$work/mylab/build" >"$work/build.log" || { cat "$work/build.log"; exit 1; }
ctest --test-dir "$work/mylab/build" --output-on-failure >"$work/test.log" || { cat "$work/test.log"; exit 1; }
echo "template: built against $config, its test passed"

(cd "$work" && env -u SGFLOW_PLUGIN_PATH "$prefix/bin/sgflow" validate mylab/graph.yaml --plugin-path mylab/build)
(cd "$work" && env -u SGFLOW_PLUGIN_PATH "$prefix/bin/sgflow" run mylab/graph.yaml --plugin-path mylab/build --quiet --no-stats)
lines=$(wc -l <"$work/out/clamp_demo.jsonl")
first=$(head -n 1 "$work/out/clamp_demo.jsonl")
last=$(tail -n 1 "$work/out/clamp_demo.jsonl")
if [[ $lines != 20 || $first != *'"value":0}'* || $last != *'"value":9}'* ]]; then
  echo "unexpected output of the template graph ($lines lines): $first ... $last"
  exit 1
fi
echo "graph: $lines clamped values through the installed sgflow and the template plugin"

# The recorder's Foxglove view through the installed sgflow: it finds lib/sgflow/viewers/ of the install.
src=$(cd "$(dirname "$0")/.." && pwd)
(cd "$work" && env -u SGFLOW_PLUGIN_PATH "$prefix/bin/sgflow" run "$src/graphs/tabletop_perception.yaml" --quiet --no-stats \
  --set world.views=1 --record view.mcap --record-edges world.frames --record-viewer foxglove)
"$prefix/bin/sgflow" record info "$work/view.mcap" | grep -q "world.frames/image *foxglove::CompressedImage *1 " ||
  { echo "the installed sgflow wrote no Foxglove view"; "$prefix/bin/sgflow" record info "$work/view.mcap"; exit 1; }
echo "record: a Foxglove image channel through the installed sgflow and its viewers/ library"

# Python stages through the installed sgflow (when the build has them): a py: entry beside a graph, run
# by the installed CLI, and the installed package imported by Debian's python3.
pydir=$(find "$prefix/lib" -type d -path '*/sgflow/python' | head -n 1)
if [[ -n $pydir ]]; then
  mkdir -p "$work/pylab"
  printf '%s\n' 'import sgflow' 'from sgflow import msg' '' 'class Twice(sgflow.Stage):' '    type = "lab.twice"' \
    '    inputs = {"in": sgflow.Input(msg.Int)}' '    outputs = {"out": sgflow.Output(msg.Int)}' '' \
    '    def process(self, ctx):' '        ctx.emit("out", msg.Int(value=2 * ctx.get("in").value))' >"$work/pylab/twice.py"
  printf '%s\n' 'name: pylab' 'plugins: [sgflow_core, py:twice.py]' 'stages:' '  n: {type: core.counter, params: {count: 3}}' \
    '  t: {type: lab.twice, inputs: {in: n.out}}' '  w: {type: core.jsonl_writer, params: {path: out.jsonl}, inputs: {in: t.out}}' >"$work/pylab/graph.yaml"
  (cd "$work/pylab" && env -u SGFLOW_PLUGIN_PATH "$prefix/bin/sgflow" run graph.yaml --quiet --no-stats)
  grep -q '"value":4' "$work/pylab/out.jsonl" || { echo "the installed sgflow did not run the Python stage"; exit 1; }
  (cd "$work/pylab" && env -u SGFLOW_PLUGIN_PATH PYTHONPATH="$pydir" /usr/bin/python3 -c \
    'import sgflow; r = sgflow.run("graph.yaml"); assert r.ok, r.error; print("python: sgflow.run through the installed package:", r.stage("t")["fired"], "firings")')
fi
