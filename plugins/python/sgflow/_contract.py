"""The contract of a Python stage, and the loader that reads it from a file (`plugins: [py:FILE]`).

The loader imports the file, finds every class deriving from sgflow.Stage and turns its class attributes
into the same contract a C++ stage declares (ports with message types, parameters with defaults,
ranges, choices and docs, reentrancy). Anything wrong is a LoadError whose text starts FILE:LINE: so the
engine can report it beside the graph file's position of the `plugins:` entry.
"""
import hashlib
import importlib.util
import inspect
import os
import re
import sys
import traceback

ANY = "any"
"""The port type that takes or forwards any message type."""


class _Sentinel:
    def __init__(self, name):
        self._name = name

    def __repr__(self):
        return "sgflow." + self._name


STOP = _Sentinel("STOP")
"""process() of a source returns sgflow.STOP when its stream has ended."""
WAIT = _Sentinel("WAIT")
"""process() of a stage whose only inputs are feedback edges returns sgflow.WAIT to sleep until a message."""


class LoadError(Exception):
    """A Python stage file that cannot be loaded, or a stage class whose contract is wrong."""


class Stage:
    """Base class of Python stages. Declare, as class attributes:

    type      the stage type name, dotted lower_snake ("py.gain")
    inputs    {port: sgflow.Input(msg.X, "doc", optional=False)}
    outputs   {port: sgflow.Output(msg.X, "doc")}, or sgflow.Output(sgflow.ANY, "doc", like="in")
    params    {name: sgflow.Param(default, "doc", range=(lo, hi), at_least=lo, choices=[...])}
    reentrant True when process() may run for several messages at once (each call still holds the GIL)

    and the methods open(self, params) (optional), process(self, ctx) and close(self) (optional).
    The class docstring is the stage's doc in `sgflow plugins`.
    """

    reentrant = False


class Input:
    def __init__(self, type, doc="", optional=False):  # noqa: A002 - the port's message type
        self.type, self.doc, self.optional = type, doc, optional


class Output:
    def __init__(self, type, doc="", like=None):  # noqa: A002
        self.type, self.doc, self.like = type, doc, like


_SCALARS = {bool: "bool", int: "int", float: "real", str: "string"}


class Param:
    """A parameter. `default` is its value, or one of the types bool, int, float, str for a parameter
    the graph must set. An empty list default names its element type with `of` (int, float or str).
    A default must lie in its range and among its choices. For a str parameter naming a file to read,
    Params.input_path(name) resolves it beside the graph file."""

    def __init__(self, default, doc="", range=None, at_least=None, choices=None, of=None):  # noqa: A002
        self.default, self.doc, self.range, self.at_least = default, doc, range, at_least
        self.choices, self.of = choices, of


def _where(cls):
    try:
        return f"{inspect.getsourcefile(cls)}:{inspect.getsourcelines(cls)[1]}"
    except (OSError, TypeError):
        return f"{sys.modules[cls.__module__].__file__}"


def _type_name(where, owner, t):
    if t == ANY:
        return ANY
    name = getattr(t, "type_name", None)
    if not isinstance(name, str):
        raise LoadError(f"{where}: {owner}: {t!r} is not a message type (use a class of sgflow.msg, e.g. msg.Real, "
                        f"or sgflow.ANY)")
    return name


def _param_spec(where, cls_name, name, p):
    owner = f"class {cls_name}: parameter '{name}'"
    if not isinstance(p, Param):
        raise LoadError(f"{where}: {owner}: declare it as sgflow.Param(default, \"doc\"), not {p!r}")
    d = p.default
    if isinstance(d, type):
        if d not in _SCALARS:
            raise LoadError(f"{where}: {owner}: a required parameter's type is bool, int, float or str, not {d.__name__}")
        ptype, default = _SCALARS[d], None
    elif isinstance(d, (list, tuple)):
        elems = {type(e) for e in d}
        if p.of is not None:
            elems.add(p.of)
        if not elems:
            raise LoadError(f"{where}: {owner}: an empty list default needs its element type: of=int, float or str")
        if elems <= {int}:
            ptype = "int[]"
        elif elems <= {int, float}:
            ptype = "real[]"
        elif elems == {str}:
            ptype = "string[]"
        else:
            raise LoadError(f"{where}: {owner}: a list holds ints, floats or strs, not {sorted(e.__name__ for e in elems)}")
        default = list(d)
    elif type(d) in _SCALARS:
        ptype, default = _SCALARS[type(d)], d
    else:
        raise LoadError(f"{where}: {owner}: its default {d!r} is not bool, int, float, str or a list of them")
    lo = hi = None
    if p.range is not None:
        try:
            lo, hi = (float(x) for x in p.range)
        except (TypeError, ValueError):
            raise LoadError(f"{where}: {owner}: range is a pair (lo, hi), not {p.range!r}") from None
    if p.at_least is not None:
        lo = float(p.at_least)
    choices = [str(c) for c in p.choices] if p.choices is not None else []
    if choices and ptype != "string":
        raise LoadError(f"{where}: {owner}: choices are for str parameters")
    if (lo is not None or hi is not None) and ptype not in ("int", "real", "int[]", "real[]"):
        raise LoadError(f"{where}: {owner}: range and at_least are for numbers, not a {ptype} parameter")
    if default is not None:
        values = default if isinstance(default, list) else [default]
        for x in values:
            if isinstance(x, (int, float)) and not isinstance(x, bool) and ((lo is not None and x < lo) or (hi is not None and x > hi)):
                raise LoadError(f"{where}: {owner}: its default {default!r} is outside its range [{lo}, {hi}]")
        if choices and default not in choices:
            raise LoadError(f"{where}: {owner}: its default {default!r} is not one of its choices {choices}")
    return {"name": name, "type": ptype, "default": default, "min": lo, "max": hi, "choices": choices,
            "doc": p.doc}


def _method(where, cls, name, arity, required):
    f = getattr(cls, name, None)
    if f is None or f is getattr(Stage, name, None):
        if required:
            raise LoadError(f"{where}: class {cls.__name__}: no {name}() method (a stage defines "
                            f"process(self, ctx); open(self, params) and close(self) are optional)")
        return
    if not callable(f):
        raise LoadError(f"{where}: class {cls.__name__}: {name} is not a method")
    try:
        sig = inspect.signature(f)
    except (TypeError, ValueError):
        return
    positional = [q for q in sig.parameters.values() if q.kind in (q.POSITIONAL_ONLY, q.POSITIONAL_OR_KEYWORD)]
    required = [q for q in positional if q.default is q.empty]
    varargs = any(q.kind == q.VAR_POSITIONAL for q in sig.parameters.values())
    if len(required) > arity or (not varargs and len(positional) < arity):
        want = {"process": "process(self, ctx)", "open": "open(self, params)", "close": "close(self)"}[name]
        raise LoadError(f"{where}: class {cls.__name__}: {name} takes {len(positional)} argument(s); it is {want}")


_TYPE_RE = re.compile(r"^[a-z][a-z0-9_]*(\.[a-z][a-z0-9_]*)+$")


def contract_of(cls):
    """The contract of one stage class, as the plain data the C++ side builds a Contract from."""
    where = _where(cls)
    t = cls.__dict__.get("type")
    if not isinstance(t, str) or not _TYPE_RE.match(t):
        raise LoadError(f"{where}: class {cls.__name__}: its `type` must be a dotted lower_snake stage type name "
                        f"such as 'py.{re.sub(r'(?<!^)(?=[A-Z])', '_', cls.__name__).lower()}', not {t!r}"
                        + (" (name the class _" + cls.__name__ + " to keep it a base class)" if t is None else ""))
    _method(where, cls, "process", 2, True)
    _method(where, cls, "open", 2, False)
    _method(where, cls, "close", 1, False)
    spec = {"type": t, "doc": inspect.cleandoc(cls.__doc__ or "").split("\n\n")[0].replace("\n", " "),
            "reentrant": bool(getattr(cls, "reentrant", False)), "inputs": [], "outputs": [], "params": []}
    for attr in ("inputs", "outputs", "params"):
        if not isinstance(getattr(cls, attr, {}), dict):
            raise LoadError(f"{where}: class {cls.__name__}: `{attr}` is a dict from name to declaration")
    for name, port in getattr(cls, "inputs", {}).items():
        if not isinstance(port, Input):
            raise LoadError(f"{where}: class {cls.__name__}: input '{name}': declare it as sgflow.Input(msg.X, \"doc\")")
        spec["inputs"].append({"name": name, "type": _type_name(where, f"class {cls.__name__}: input '{name}'", port.type),
                               "doc": port.doc, "optional": bool(port.optional)})
    for name, port in getattr(cls, "outputs", {}).items():
        if not isinstance(port, Output):
            raise LoadError(f"{where}: class {cls.__name__}: output '{name}': declare it as sgflow.Output(msg.X, \"doc\")")
        like = port.like or ""
        ptype = _type_name(where, f"class {cls.__name__}: output '{name}'", port.type)
        if like and (ptype != ANY or like not in getattr(cls, "inputs", {})):
            raise LoadError(f"{where}: class {cls.__name__}: output '{name}': like= names an input, on an sgflow.ANY output")
        spec["outputs"].append({"name": name, "type": ptype, "doc": port.doc, "like": like})
    for name, p in getattr(cls, "params", {}).items():
        spec["params"].append(_param_spec(where, cls.__name__, name, p))
    return spec


_loaded = {}  # absolute path -> (mtime, [(spec, cls)])


def _syntax_error_text(e):
    text = f"{e.filename}:{e.lineno}:{e.offset or 0}: {type(e).__name__}: {e.msg}"
    if e.text:
        text += "\n    " + e.text.rstrip("\n") + "\n    " + " " * max((e.offset or 1) - 1, 0) + "^"
    return text


def load_file(path):
    """Imports a stage file and returns [(contract, class)] for its stage classes; raises LoadError."""
    path = os.path.abspath(path)
    try:
        mtime = os.stat(path).st_mtime_ns
    except OSError as e:
        raise LoadError(f"{path}: cannot read it: {e.strerror}") from None
    cached = _loaded.get(path)
    if cached and cached[0] == mtime:
        return cached[1]
    stem = re.sub(r"\W", "_", os.path.splitext(os.path.basename(path))[0])
    name = f"sgflow_stages_{stem}_{hashlib.sha1(path.encode()).hexdigest()[:8]}"
    folder = os.path.dirname(path)
    if folder not in sys.path:
        sys.path.append(folder)  # the file may import its neighbours; last, so none shadows a module elsewhere
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except SyntaxError as e:
        del sys.modules[name]
        raise LoadError(_syntax_error_text(e)) from None
    except Exception:
        del sys.modules[name]
        raise LoadError(f"{path}: importing it raised an exception:\n{traceback.format_exc().rstrip()}") from None
    found = []
    for value in list(vars(module).values()):
        if (isinstance(value, type) and issubclass(value, Stage) and value is not Stage
                and value.__module__ == name and not value.__name__.startswith("_")):
            found.append((contract_of(value), value))
    if not found:
        raise LoadError(f"{path}: it defines no stage class (a class deriving from sgflow.Stage with a `type`)")
    seen = {}
    for c, cls in found:
        if c["type"] in seen:
            raise LoadError(f"{_where(cls)}: class {cls.__name__}: stage type '{c['type']}' is also class {seen[c['type']]}'s")
        seen[c["type"]] = cls.__name__
    _loaded[path] = (mtime, found)
    return found
