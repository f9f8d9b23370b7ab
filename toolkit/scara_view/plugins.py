"""Name registries for the swappable parts: detectors and trackers.

A plugin is a class registered under a name in an entry-point group of its
distribution's ``pyproject.toml``::

    [project.entry-points."scara_view.detectors"]
    my-detector = "my_package.module:MyDetector"

`load` looks a name up and raises a `ValueError` listing the valid names.
Classes may also be registered at run time with `register` (tests, notebooks).
"""

from __future__ import annotations

import inspect
import re
from dataclasses import dataclass
from importlib.metadata import entry_points

GROUPS = {"detector": "scara_view.detectors", "tracker": "scara_view.trackers"}
_runtime: dict[str, dict[str, type]] = {g: {} for g in GROUPS}


def register(kind: str, name: str, cls: type) -> None:
    """Register `cls` under `name` for this process (``kind``: detector | tracker)."""
    _runtime[kind][name] = cls


def available(kind: str) -> list[str]:
    """Names of every registered plugin of a kind, sorted."""
    names = {ep.name for ep in entry_points(group=GROUPS[kind])}
    return sorted(names | set(_runtime[kind]))


def load(kind: str, name: str) -> type:
    """The plugin class registered as `name`.

    Raises
    ------
    ValueError
        Unknown name; the message lists the valid ones.
    """
    if name in _runtime[kind]:
        return _runtime[kind][name]
    for ep in entry_points(group=GROUPS[kind]):
        if ep.name == name:
            return ep.load()
    raise ValueError(f"unknown {kind} {name!r}; available: {', '.join(available(kind))}")


# -- what a plugin takes: options, defaults, one line each ----------------------
# Parameters every detector or tracker gets from the pipeline, not from the user.
_FIXED = {"self", "markers", "image_size", "camera", "annotations"}
_RST = re.compile(r":[a-z]+:`([^`]*)`|``([^`]*)``|`([^`]*)`")
# Pointers into the code mean nothing on a terminal: "(see the module docstring)", "(see `X`)".
_SEE = re.compile(r"\s*\((?:see|as in) [^()]*\)")


@dataclass(frozen=True)
class PluginOption:
    """One option of a plugin: a keyword argument of its constructor.

    Attributes
    ----------
    name : str
    default : str
        The default as a user would type it, or ``auto`` when it is worked
        out from the session (None or a sentinel in the signature).
    doc : str
        One line, plain text, from the class's numpydoc ``Parameters``.
    """

    name: str
    default: str
    doc: str


def plain_text(text: str) -> str:
    """Text for a terminal: no reStructuredText roles and literals (``x``, `x`, :func:`x`),
    no pointers into the code ("(see the module docstring)")."""
    text = _SEE.sub("", text)
    return _RST.sub(lambda m: next(g for g in m.groups() if g is not None), text)


def _first_sentence(text: str) -> str:
    text = " ".join(text.split())
    m = re.search(r"(?<=[a-z0-9)\]])\.(\s|$)", text)
    return text[: m.start() + 1] if m else text


def _numpydoc_parameters(doc: str) -> list[tuple[list[str], str, str]]:
    """``(names, type, description)`` of each entry of a numpydoc ``Parameters`` section."""
    lines = doc.splitlines()

    def underline(i):
        return i + 1 < len(lines) and lines[i].strip() and set(lines[i + 1].strip()) == {"-"}

    start = next((i for i in range(len(lines)) if lines[i].strip() == "Parameters"
                  and underline(i)), None)
    if start is None:
        return []
    entries: list[tuple[list[str], str, list[str]]] = []
    for i in range(start + 2, len(lines)):
        ln = lines[i]
        if underline(i):
            break  # the next section
        if ln and not ln[0].isspace():
            head, _, kind = ln.partition(" : ")
            entries.append(([n.strip() for n in head.split(",") if n.strip()], kind.strip(), []))
        elif ln.strip() and entries:
            entries[-1][2].append(ln.strip())
    return [(names, kind, " ".join(desc)) for names, kind, desc in entries]


def parameter_docs(cls) -> dict[str, str]:
    """Parameter name -> one plain line, from the numpydoc of `cls` and its bases."""
    out: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        doc = inspect.getdoc(klass) if klass.__doc__ else None
        for names, kind, desc in _numpydoc_parameters(doc or ""):
            line = _first_sentence(plain_text(desc))
            if kind.startswith("{"):  # numpydoc's set of choices: {'a', 'b'}
                choices = [c.strip(" '\"") for c in kind[1:kind.index("}")].split(",")]
                line = f"{line} One of: {', '.join(choices)}.".strip()
            for n in names:
                out[n] = line
    return out


def _default_text(value) -> str:
    if value is None or value is inspect.Parameter.empty:
        return "auto"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (int, float, str)):
        return str(value)
    if isinstance(value, tuple) and all(isinstance(v, (int, float)) for v in value):
        return ",".join(str(v) for v in value)
    return "auto"


def plugin_options(cls) -> list[PluginOption]:
    """The options a plugin class takes, in the order of its constructor."""
    try:
        params = inspect.signature(cls.__init__).parameters.values()
    except (TypeError, ValueError):
        return []
    docs = parameter_docs(cls)
    out = []
    for p in params:
        if p.name in _FIXED or p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL):
            continue
        out.append(PluginOption(p.name, _default_text(p.default), docs.get(p.name, "")))
    return out


def unknown_options_message(cls, unknown) -> str:
    """``X got unknown options: a, b; valid: c, d`` for a plugin constructor."""
    valid = ", ".join(o.name for o in plugin_options(cls)) or "none"
    return f"{cls.__name__} got unknown options: {', '.join(unknown)}; valid: {valid}"


def plugin_summary(cls) -> str:
    """The first line of a plugin's docstring, as plain text."""
    doc = (inspect.getdoc(cls) or "").strip().splitlines()
    return plain_text(doc[0]) if doc else ""
