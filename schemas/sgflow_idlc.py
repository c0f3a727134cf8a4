#!/usr/bin/env python3
"""sgflow_idlc: OMG IDL (the subset sgflow's schemas use) -> C++ message types.

For every IDL file it writes <out>/include/sgflow/msg/<name>.hpp and <out>/src/<name>.cpp:
  * plain C++ structs with public members (aggregate-initialisable: msg::Int{5}), so in-process edges
    pass them with no serialization and no accessor boilerplate;
  * Fast CDR serialization whose wire format is the one fastddsgen generates for the same IDL (a test
    checks this against fastddsgen's own output), plus the exact serialized size;
  * a JSON writer for the JSONL sink and logs;
  * the sgflow registration: the type name (module path, dotted) and a 64-bit hash of the definition,
    in which a nested type contributes its own hash, so changing any field anywhere changes it.
It also writes <out>/include/sgflow/messages.hpp including every generated header.

Supported: module, struct, enum, #include "x.idl", // and /* */ comments, the basic types, string,
sequence<T> (bounded or not) and fixed arrays T name[N].
"""
import argparse
import pathlib
import re
import sys

PRIMITIVES = {
    "boolean": ("bool", 1), "octet": ("std::uint8_t", 1), "char": ("char", 1),
    "short": ("std::int16_t", 2), "unsigned short": ("std::uint16_t", 2),
    "long": ("std::int32_t", 4), "unsigned long": ("std::uint32_t", 4),
    "long long": ("std::int64_t", 8), "unsigned long long": ("std::uint64_t", 8),
    "float": ("float", 4), "double": ("double", 8),
}


class IdlError(Exception):
    pass


def strip_comments(text):
    text = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


class Type:
    def __init__(self, kind, name=None, element=None, size=None):
        self.kind = kind        # primitive | string | sequence | struct | enum
        self.name = name        # primitive idl name, or scoped name of struct/enum
        self.element = element  # for sequence
        self.size = size        # primitive size

    def canonical(self, types):
        if self.kind == "primitive":
            return self.name
        if self.kind == "string":
            return "string"
        if self.kind == "sequence":
            return "sequence<" + self.element.canonical(types) + ">"
        decl = types[self.name]
        return f"{self.name}#{decl.hash:016x}"


class Member:
    def __init__(self, type_, name, array):
        self.type, self.name, self.array = type_, name, array


class Struct:
    def __init__(self, scope, name, members, source):
        self.scope, self.name, self.members, self.source = scope, name, members, source
        self.hash = None

    @property
    def full(self):
        return "::".join(self.scope + [self.name])

    @property
    def dotted(self):
        return ".".join(self.scope + [self.name])


class Enum:
    def __init__(self, scope, name, values, source):
        self.scope, self.name, self.values, self.source = scope, name, values, source
        self.hash = fnv1a(f"enum {'.'.join(scope + [name])}{{{','.join(values)}}}")

    @property
    def full(self):
        return "::".join(self.scope + [self.name])


def fnv1a(text):
    h = 0xCBF29CE484222325
    for b in text.encode():
        h ^= b
        h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


TOKEN = re.compile(r"\s*(::|[A-Za-z_][A-Za-z0-9_]*|\d+|[{}<>;,\[\]])")


class Parser:
    def __init__(self, path, types, order):
        self.path = path
        self.types = types      # scoped name -> Struct/Enum (all files)
        self.order = order      # declarations of this file, in order
        self.includes = []

    def parse(self):
        text = self.path.read_text()
        for line in text.splitlines():
            m = re.match(r'\s*#include\s+"([^"]+)"', line)
            if m:
                self.includes.append(m.group(1))
        body = "\n".join("" if l.lstrip().startswith("#") else l for l in strip_comments(text).splitlines())
        self.tokens = []
        pos = 0
        while pos < len(body):
            m = TOKEN.match(body, pos)
            if not m:
                if body[pos:].strip() == "":
                    break
                line = body.count("\n", 0, pos) + 1
                raise IdlError(f"{self.path}:{line}: unexpected text '{body[pos:pos + 20].strip()}'")
            self.tokens.append((m.group(1), body.count("\n", 0, m.start(1)) + 1))
            pos = m.end()
        self.i = 0
        self.definitions([])

    def peek(self, k=0):
        return self.tokens[self.i + k][0] if self.i + k < len(self.tokens) else None

    def take(self, expected=None):
        if self.i >= len(self.tokens):
            raise IdlError(f"{self.path}: unexpected end of file" + (f", expected '{expected}'" if expected else ""))
        tok, line = self.tokens[self.i]
        if expected is not None and tok != expected:
            raise IdlError(f"{self.path}:{line}: expected '{expected}', found '{tok}'")
        self.i += 1
        return tok

    def line(self):
        return self.tokens[min(self.i, len(self.tokens) - 1)][1]

    def definitions(self, scope):
        while self.peek() is not None and self.peek() != "}":
            kw = self.take()
            if kw == "module":
                name = self.take()
                self.take("{")
                self.definitions(scope + [name])
                self.take("}")
                self.take(";")
            elif kw == "struct":
                self.struct(scope)
            elif kw == "enum":
                self.enum(scope)
            else:
                raise IdlError(f"{self.path}:{self.line()}: expected module, struct or enum, found '{kw}'")

    def resolve(self, name, scope):
        # Innermost scope first, as IDL scoping rules say.
        for k in range(len(scope), -1, -1):
            candidate = "::".join(scope[:k] + [name])
            if candidate in self.types:
                return candidate
        raise IdlError(f"{self.path}:{self.line()}: unknown type '{name}'")

    def type_spec(self, scope):
        tok = self.take()
        if tok == "unsigned":
            nxt = self.take()
            if nxt == "long" and self.peek() == "long":
                self.take()
                nxt = "long long"
            name = "unsigned " + nxt
            if name not in PRIMITIVES:
                raise IdlError(f"{self.path}:{self.line()}: unknown type '{name}'")
            return Type("primitive", name, size=PRIMITIVES[name][1])
        if tok == "long" and self.peek() == "long":
            self.take()
            tok = "long long"
        if tok in PRIMITIVES:
            return Type("primitive", tok, size=PRIMITIVES[tok][1])
        if tok == "string":
            return Type("string")
        if tok == "sequence":
            self.take("<")
            element = self.type_spec(scope)
            if self.peek() == ",":
                self.take(",")
                self.take()  # bound: accepted, not enforced on the C++ side
            self.take(">")
            return Type("sequence", element=element)
        name = tok
        while self.peek() == "::":
            self.take("::")
            name += "::" + self.take()
        full = self.resolve(name, scope)
        return Type("struct" if isinstance(self.types[full], Struct) else "enum", full)

    def struct(self, scope):
        start = self.line()
        name = self.take()
        self.take("{")
        members = []
        while self.peek() != "}":
            t = self.type_spec(scope)
            while True:
                member = self.take()
                array = None
                if self.peek() == "[":
                    self.take("[")
                    array = int(self.take())
                    self.take("]")
                members.append(Member(t, member, array))
                if self.peek() == ",":
                    self.take(",")
                    continue
                break
            self.take(";")
        self.take("}")
        self.take(";")
        s = Struct(scope, name, members, f"{self.path.name}:{start}")
        if s.full in self.types:
            raise IdlError(f"{self.path}:{start}: '{s.full}' is defined twice")
        canonical = "struct " + s.dotted + "{" + ";".join(
            m.type.canonical(self.types) + " " + m.name + (f"[{m.array}]" if m.array else "") for m in members) + "}"
        s.hash = fnv1a(canonical)
        self.types[s.full] = s
        self.order.append(s)

    def enum(self, scope):
        name = self.take()
        self.take("{")
        values = [self.take()]
        while self.peek() == ",":
            self.take(",")
            values.append(self.take())
        self.take("}")
        self.take(";")
        e = Enum(scope, name, values, self.path.name)
        self.types[e.full] = e
        self.order.append(e)


def cpp_type(t, types):
    if t.kind == "primitive":
        return PRIMITIVES[t.name][0]
    if t.kind == "string":
        return "std::string"
    if t.kind == "sequence":
        return f"std::vector<{cpp_type(t.element, types)}>"
    return "::" + t.name


def member_type(m, types):
    base = cpp_type(m.type, types)
    return f"std::array<{base}, {m.array}>" if m.array else base


def is_plain(t):
    return t.kind == "primitive" and t.name != "boolean"


def emit_write(t, expr, ind):
    """Fast CDR serialization of `expr` of type t, as fastddsgen lays it out."""
    if t.kind in ("primitive", "string"):
        return [f"{ind}cdr << {expr};"]
    if t.kind == "enum":
        return [f"{ind}cdr << static_cast<std::uint32_t>({expr});"]
    if t.kind == "struct":
        return [f"{ind}cdr_write(cdr, {expr});"]
    el = t.element
    if el.kind in ("primitive", "string"):
        return [f"{ind}cdr << {expr};"]
    return [f"{ind}cdr << static_cast<std::uint32_t>({expr}.size());",
            f"{ind}for (const auto& e : {expr}) {{"] + emit_write(el, "e", ind + "  ") + [f"{ind}}}"]


def emit_read(t, expr, ind):
    if t.kind in ("primitive", "string"):
        return [f"{ind}cdr >> {expr};"]
    if t.kind == "enum":
        return [f"{ind}{{ std::uint32_t v = 0; cdr >> v; {expr} = static_cast<decltype({expr})>(v); }}"]
    if t.kind == "struct":
        return [f"{ind}cdr_read(cdr, {expr});"]
    el = t.element
    if el.kind == "primitive" and el.size <= 4 and el.name not in ("boolean", "char"):
        # Images and depth maps: one copy out of the buffer (Fast CDR's own path zero-fills the vector
        # first, then copies). Elements of up to 4 bytes need no padding after the length.
        return [f"{ind}read_array(cdr, {expr});"]
    if el.kind in ("primitive", "string"):
        # The length a sample claims is checked against the bytes it has before anything is allocated.
        per = 4 if el.kind == "string" else max(1, el.size)
        return [f"{ind}check_room(cdr, {per});",
                f"{ind}cdr >> {expr};"]
    return [f"{ind}{{",
            f"{ind}  std::uint32_t n = 0;",
            f"{ind}  cdr >> n;",
            f"{ind}  require_bytes(cdr, n);  // every element takes at least one byte",
            f"{ind}  {expr}.resize(n);",
            f"{ind}  for (auto& e : {expr}) {{"] + emit_read(el, "e", ind + "    ") + [f"{ind}  }}", f"{ind}}}"]


def emit_size(t, expr, ind):
    """Adds the serialized size of expr to `a` (the running offset), with CDR alignment."""
    if t.kind == "primitive":
        s = t.size
        return [f"{ind}a += {s} + Cdr::alignment(a, {s});"]
    if t.kind == "enum":
        return [f"{ind}a += 4 + Cdr::alignment(a, 4);"]
    if t.kind == "string":
        return [f"{ind}a += 4 + Cdr::alignment(a, 4) + {expr}.size() + 1;"]
    if t.kind == "struct":
        return [f"{ind}a = cdr_size({expr}, a);"]
    el = t.element
    lines = [f"{ind}a += 4 + Cdr::alignment(a, 4);"]
    if el.kind == "primitive":
        s = el.size
        lines.append(f"{ind}if (!{expr}.empty()) a += {expr}.size() * {s} + Cdr::alignment(a, {s});")
    else:
        lines += [f"{ind}for (const auto& e : {expr}) {{"] + emit_size(el, "e", ind + "  ") + [f"{ind}}}"]
    return lines


def emit_json(t, expr, ind):
    if t.kind == "primitive":
        if t.name == "boolean":
            return [f'{ind}out += {expr} ? "true" : "false";']
        if t.name == "char":
            return [f"{ind}::sgflow::detail::append_json_string(out, std::string(1, {expr}));"]
        if t.name == "float":
            return [f"{ind}::sgflow::detail::append_json_number(out, {expr});"]
        if t.name == "double":
            return [f"{ind}::sgflow::detail::append_json_number(out, {expr});"]
        return [f"{ind}out += std::to_string({expr});"]
    if t.kind == "enum":
        return [f"{ind}out += std::to_string(static_cast<std::uint32_t>({expr}));"]
    if t.kind == "string":
        return [f"{ind}::sgflow::detail::append_json_string(out, {expr});"]
    if t.kind == "struct":
        return [f"{ind}write_json({expr}, out);"]
    el = t.element
    lines = []
    if el.kind == "primitive":
        # Large numeric sequences (images, depth) are summarised, not dumped (beyond the engine's limit:
        # 64 elements, unlimited where `sgflow replay --check` looks for the first differing element).
        lines += [f"{ind}if ({expr}.size() > ::sgflow::detail::json_array_summary_limit()) {{",
                  f'{ind}  out += "{{\\"size\\":" + std::to_string({expr}.size()) + "}}";',
                  f"{ind}}} else {{"]
        inner = ind + "  "
    else:
        inner = ind
        lines.append(f"{ind}{{")
    lines += [f"{inner}out += '[';", f"{inner}bool first = true;", f"{inner}for (const auto& e : {expr}) {{",
              f"{inner}  if (!first) out += ',';", f"{inner}  first = false;"]
    lines += emit_json(el, "e", inner + "  ")
    lines += [f"{inner}}}", f"{inner}out += ']';", f"{ind}}}"]
    return lines


def member_lines(mem, emit, ref):
    """The code `emit` makes for one member, looping over the elements of a fixed array."""
    if mem.array:
        return [f"  for ({ref} e : m.{mem.name}) {{"] + emit(mem.type, "e", "    ") + ["  }"]
    return emit(mem.type, f"m.{mem.name}", "  ")


def generate(idl_path, out_dir, types, order, includes):
    stem = idl_path.stem
    h = []
    h.append(f"// Generated by schemas/sgflow_idlc.py from schemas/idl/{idl_path.name}. Do not edit.")
    h.append("#pragma once\n")
    h.append("#include <sgflow/message.hpp>\n")
    for inc in includes:
        h.append(f"#include <sgflow/msg/{pathlib.Path(inc).stem}.hpp>")
    h.append("#include <array>\n#include <cstddef>\n#include <cstdint>\n#include <string>\n#include <vector>\n")
    c = []
    c.append(f"// Generated by schemas/sgflow_idlc.py from schemas/idl/{idl_path.name}. Do not edit.")
    c.append(f"#include <sgflow/msg/{stem}.hpp>\n")
    c.append("#include <fastcdr/Cdr.h>")
    c.append("#include <fastcdr/exceptions/NotEnoughMemoryException.h>\n")
    c.append("#include <cstring>\n")
    c.append("using eprosima::fastcdr::Cdr;\n")
    c.append("namespace sgflow::detail {")
    c.append("// Engine (core_types.cpp): numeric sequences longer than this are written to JSON as {\"size\": N}.")
    c.append("std::size_t json_array_summary_limit() noexcept;")
    c.append("}  // namespace sgflow::detail\n")
    c.append("namespace {")
    c.append("// Throws unless `bytes` more bytes follow (the stream's position is kept): a length read from a sample")
    c.append("// is checked before it sizes an allocation.")
    c.append("[[maybe_unused]] void require_bytes(Cdr& cdr, std::uint64_t bytes) {")
    c.append("  Cdr::state before = cdr.getState();")
    c.append("  const bool room = bytes <= 0xffffffffull && cdr.jump(static_cast<std::size_t>(bytes));")
    c.append("  cdr.setState(before);")
    c.append("  if (!room) throw eprosima::fastcdr::exception::NotEnoughMemoryException(\"a sequence is longer than the sample\");")
    c.append("}")
    c.append("// The next sequence's length (read ahead, the position kept) times `per` bytes must follow it.")
    c.append("[[maybe_unused]] void check_room(Cdr& cdr, std::uint64_t per) {")
    c.append("  Cdr::state before = cdr.getState();")
    c.append("  std::uint32_t n = 0;")
    c.append("  cdr >> n;")
    c.append("  const bool room = static_cast<std::uint64_t>(n) * per <= 0xffffffffull && cdr.jump(static_cast<std::size_t>(n * per));")
    c.append("  cdr.setState(before);")
    c.append("  if (!room) throw eprosima::fastcdr::exception::NotEnoughMemoryException(\"a sequence is longer than the sample\");")
    c.append("}")
    c.append("template <class T>")
    c.append("[[maybe_unused]] void read_array(Cdr& cdr, std::vector<T>& out) {")
    c.append("  std::uint32_t n = 0;")
    c.append("  cdr >> n;")
    c.append("  if (cdr.endianness() != Cdr::DEFAULT_ENDIAN && sizeof(T) > 1) {")
    c.append("    require_bytes(cdr, static_cast<std::uint64_t>(n) * sizeof(T));")
    c.append("    out.resize(n);")
    c.append("    if (n > 0) cdr.deserializeArray(out.data(), n);")
    c.append("    return;")
    c.append("  }")
    c.append("  const char* p = cdr.getCurrentPosition();")
    c.append("  if (!cdr.jump(static_cast<std::size_t>(n) * sizeof(T))) {")
    c.append("    throw eprosima::fastcdr::exception::NotEnoughMemoryException(\"a sequence is longer than the sample\");")
    c.append("  }")
    c.append("  out.resize(0);")
    c.append("  out.reserve(n);")
    c.append("  out.insert(out.end(), reinterpret_cast<const T*>(p), reinterpret_cast<const T*>(p) + n);")
    c.append("}")
    c.append("}  // namespace\n")
    traits = []
    for d in order:
        ns = "::".join(d.scope)
        if isinstance(d, Enum):
            h.append(f"namespace {ns} {{\nenum class {d.name} : std::uint32_t {{ {', '.join(d.values)} }};\n}}  // namespace {ns}\n")
            continue
        h.append(f"namespace {ns} {{\n")
        h.append(f"/// IDL struct {d.dotted} ({d.source}); definition hash {d.hash:016x}.")
        h.append(f"struct {d.name} {{")
        for m in d.members:
            h.append(f"  {member_type(m, types)} {m.name}{{}};")
        h.append("};\n")
        h.append(f"void cdr_write(eprosima::fastcdr::Cdr& cdr, const {d.name}& m);")
        h.append(f"void cdr_read(eprosima::fastcdr::Cdr& cdr, {d.name}& m);")
        h.append(f"/// Serialized size of m when it starts at offset `a` of a CDR stream; returns the end offset.")
        h.append(f"std::size_t cdr_size(const {d.name}& m, std::size_t a = 0);")
        h.append(f"void write_json(const {d.name}& m, std::string& out);")
        h.append(f"\n}}  // namespace {ns}\n")
        traits.append(
            f"template <>\nstruct sgflow::MessageTraits<::{d.full}> {{\n"
            f"  static constexpr std::string_view name = \"{d.dotted}\";\n"
            f"  static constexpr std::uint64_t hash = 0x{d.hash:016x}ull;\n"
            f"  static std::size_t wire_size(const ::{d.full}& m) {{ return ::{d.full.rsplit('::', 1)[0]}::cdr_size(m); }}\n"
            f"  static void wire_write(const ::{d.full}& m, eprosima::fastcdr::Cdr& cdr) {{ ::{d.full.rsplit('::', 1)[0]}::cdr_write(cdr, m); }}\n"
            f"  static void wire_read(::{d.full}& m, eprosima::fastcdr::Cdr& cdr) {{ ::{d.full.rsplit('::', 1)[0]}::cdr_read(cdr, m); }}\n"
            f"}};\n")
        c.append(f"namespace {ns} {{\n")
        c.append(f"void cdr_write(Cdr& cdr, const {d.name}& m) {{")
        for mem in d.members:
            c += member_lines(mem, emit_write, "const auto&")
        if not d.members:
            c.append("  (void)cdr;\n  (void)m;")
        c.append("}\n")
        c.append(f"void cdr_read(Cdr& cdr, {d.name}& m) {{")
        for mem in d.members:
            c += member_lines(mem, emit_read, "auto&")
        if not d.members:
            c.append("  (void)cdr;\n  (void)m;")
        c.append("}\n")
        c.append(f"std::size_t cdr_size(const {d.name}& m, std::size_t a) {{")
        c.append("  (void)m;")
        for mem in d.members:
            c += member_lines(mem, emit_size, "const auto&")
        c.append("  return a;\n}\n")
        c.append(f"void write_json(const {d.name}& m, std::string& out) {{")
        c.append("  out += '{';")
        for k, mem in enumerate(d.members):
            c.append(f"  out += \"{',' if k else ''}\\\"{mem.name}\\\":\";")
            if mem.array:
                c.append("  {")
                c.append("    out += '[';")
                c.append("    bool first = true;")
                c.append(f"    for (const auto& e : m.{mem.name}) {{")
                c.append("      if (!first) out += ',';")
                c.append("      first = false;")
                c += emit_json(mem.type, "e", "      ")
                c.append("    }")
                c.append("    out += ']';")
                c.append("  }")
            else:
                c += emit_json(mem.type, f"m.{mem.name}", "  ")
        if not d.members:
            c.append("  (void)m;")
        c.append("  out += '}';\n}\n")
        c.append(f"}}  // namespace {ns}\n")
    h.append("namespace eprosima::fastcdr {\nclass Cdr;\n}\n")
    h += traits
    (out_dir / "include" / "sgflow" / "msg").mkdir(parents=True, exist_ok=True)
    (out_dir / "src").mkdir(parents=True, exist_ok=True)
    write_if_changed(out_dir / "include" / "sgflow" / "msg" / f"{stem}.hpp", "\n".join(h) + "\n")
    write_if_changed(out_dir / "src" / f"{stem}.cpp", "\n".join(c) + "\n")


def py_kind(t):
    """How the Python bindings expose a member of type t (see plugins/python/src/pymsg.hpp)."""
    if t.kind in ("primitive", "string", "enum"):
        return "value"
    if t.kind == "struct":
        return "struct"
    e = t.element
    if e.kind == "primitive" and e.name not in ("boolean", "char"):
        return "numeric"
    if e.kind == "struct":
        return "structs"
    return "stl"  # strings, booleans, enums, nested sequences: a Python list, copied


def generate_python(types, parsed, out_path):
    """One C++ source binding every message type with pybind11: sgflow::python::bind_messages."""
    c = ["// Generated by schemas/sgflow_idlc.py --python from schemas/idl. Do not edit.",
         '#include "pymsg.hpp"', "", "#include <sgflow/messages.hpp>", "",
         "namespace sgflow::python {", "namespace {", ""]
    body = []
    for path, (order, _includes) in parsed.items():
        for d in order:
            if isinstance(d, Enum):
                body.append(f'  py::enum_<::{d.full}>(m, "{d.name}")')
                for v in d.values:
                    body.append(f'      .value("{v}", ::{d.full}::{v})')
                body.append("      ;")
                continue
            T = f"::{d.full}"
            fn = d.full.replace("::", "_")
            for mem in d.members:
                if mem.array:
                    raise IdlError(f"{d.source}: {d.name}.{mem.name}: fixed arrays have no Python binding yet")
                k = py_kind(mem.type)
                ct = cpp_type(mem.type, types)
                get = f"py::object get_{fn}_{mem.name}(const Msg<{T}>& s)"
                sett = f"void set_{fn}_{mem.name}(const Msg<{T}>& s, py::handle v)"
                field = f'"{d.name}.{mem.name}"'
                if k == "value":
                    c += [f"{get} {{ return py::cast(s.get().{mem.name}); }}",
                          f"{sett} {{ s.mut().{mem.name} = value_of<{ct}>(v, {field}, \"{mem.type.canonical(types).split('#')[0]}\"); }}"]
                elif k == "struct":
                    c += [f"{get} {{ return py::cast(member_view<{ct}>(s, s.get().{mem.name})); }}",
                          f"{sett} {{ s.mut().{mem.name} = as_msg<{ct}>(v, {field}).get(); }}"]
                elif k == "numeric":
                    e = cpp_type(mem.type.element, types)
                    c += [f"{get} {{ return numeric_get<{e}>(s, s.get().{mem.name}); }}",
                          f"{sett} {{ numeric_set<{e}>(s.mut().{mem.name}, v, {field}); }}"]
                elif k == "structs":
                    e = cpp_type(mem.type.element, types)
                    c += [f"{get} {{ return structs_get<{e}>(s, s.get().{mem.name}); }}",
                          f"{sett} {{ structs_set<{e}>(s.mut().{mem.name}, v, {field}); }}"]
                else:
                    c += [f"{get} {{ return py::cast(s.get().{mem.name}); }}",
                          f"{sett} {{ s.mut().{mem.name} = value_of<{ct}>(v, {field}, \"{mem.type.canonical(types).split('#')[0]}\"); }}"]
            names = ", ".join(m.name for m in d.members)
            c.append(f"Msg<{T}> make_{fn}(const py::kwargs& kw) {{")
            c.append(f"  auto s = Msg<{T}>::make();")
            c.append("  for (const auto& item : kw) {")
            c.append("    const auto key = item.first.cast<std::string>();")
            if d.members:
                for i, mem in enumerate(d.members):
                    c.append(f'    {"if" if i == 0 else "else if"} (key == "{mem.name}") set_{fn}_{mem.name}(s, item.second);')
                c.append(f'    else raise_unknown_field("{d.dotted}", key, "{names}");')
            else:
                c.append(f'    raise_unknown_field("{d.dotted}", key, "none");')
            c.append("  }\n  return s;\n}\n")
            body.append("  {")
            doc = f"{d.dotted} ({d.source}). Fields: {names or 'none'}."
            body.append(f'    py::class_<Msg<{T}>> cls(m, "{d.name}", "{doc}");')
            body.append(f"    cls.def(py::init(&make_{fn}));")
            for mem in d.members:
                body.append(f'    cls.def_property("{mem.name}", &get_{fn}_{mem.name}, &set_{fn}_{mem.name});')
            body.append(f'    cls.attr("fields") = py::make_tuple({", ".join(chr(34) + m.name + chr(34) for m in d.members)});')
            body.append("    finish_class(cls);")
            body.append("  }")
    c += ["}  // namespace", "", "void bind_messages(py::module_& m) {"] + body + ["}", "", "}  // namespace sgflow::python", ""]
    out_path = pathlib.Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    write_if_changed(out_path, "\n".join(c))


def write_if_changed(path, text):
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", help="output directory (C++ message types)")
    ap.add_argument("--python", metavar="FILE", help="write only the pybind11 bindings of every type to FILE (plugins/python)")
    ap.add_argument("idl", nargs="+", help="IDL files, included ones before those that include them")
    args = ap.parse_args()
    types = {}
    parsed = {}
    try:
        for path in map(pathlib.Path, args.idl):
            order = []
            p = Parser(path, types, order)
            p.parse()
            parsed[path] = (order, p.includes)
    except IdlError as e:
        print(f"sgflow_idlc: {e}", file=sys.stderr)
        return 1
    if args.python:
        try:
            generate_python(types, parsed, args.python)
        except IdlError as e:
            print(f"sgflow_idlc: {e}", file=sys.stderr)
            return 1
        return 0
    out = pathlib.Path(args.out)
    for path, (order, includes) in parsed.items():
        generate(path, out, types, order, includes)
    umbrella = ["// Generated by schemas/sgflow_idlc.py: every message type of schemas/idl/. Do not edit.", "#pragma once"]
    umbrella += [f"#include <sgflow/msg/{p.stem}.hpp>" for p in parsed]
    write_if_changed(out / "include" / "sgflow" / "messages.hpp", "\n".join(umbrella) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
