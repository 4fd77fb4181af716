"""Griffe extension: read robomodel's numpydoc docstrings as numpydoc readers do.

mkdocstrings reads Markdown; robomodel's docstrings are numpy style, written for
``help()``, an editor and numpydoc. This extension closes the gap once the package is
loaded, without changing the source (only robomodel's own modules are touched):

- **Sphinx roles** (``:class:`Trajectory```, ``:func:`~robomodel.ik.solve```,
  ``:meth:`fit```) become links. A name is resolved as Python would see it from where
  the docstring is (the object's members, its parents' scope, its module's imports) and
  links to the object's canonical path. A name that resolves outside robomodel (numpy,
  torch, scikit-learn ...) becomes plain code: the reference is built offline, with no
  other project's inventory. A private target links only where it is rendered. A
  robomodel name that does not resolve stays a link as written, so that the strict
  build fails and names it.
- **Maths** (``:math:`f(x) = \\sum_e w_e```) is shown as code: the site is built and
  read offline, with no MathJax from a CDN.
- **Lazy exports**: ``robomodel.learners`` and ``robomodel.control`` import their heavy
  members on first use through a module ``_LAZY`` table; its names are added as aliases,
  so ``robomodel.learners.GMR`` resolves as it does at run time.
- **Re-exports shown once**: a package that re-exports its submodules' names
  (``robomodel.robots.Robot`` is ``robomodel.robots.robot.Robot``) shows them where they
  are defined, under their submodule on the same page, not twice; the names still resolve.
- **Doctests outside an Examples section** (a module's summary often shows one) are
  shown as code, as numpydoc shows them, not as Markdown quotes (``>>>``).
- **Undocumented instance attributes** (``self.kp = kp`` in ``__init__``) are left out
  unless a docstring links to them: the class's Parameters and Attributes sections
  already say what they are.
- **Descriptions on the name line** (``kp, kd : gains (N m/rad), one per joint.``):
  numpydoc puts a type there, and many robomodel entries put the description. An entry
  whose text reads as prose, not as a type, is shown as the description, with the type
  taken from the signature.
"""

from __future__ import annotations

import ast
import re
from typing import Any

import griffe

_ROLE = re.compile(
    r":(?:py:)?(?P<role>class|func|meth|attr|data|mod|exc|obj|const):`(?P<body>[^`]+)`"
)
_MATH = re.compile(r":math:`(?P<body>[^`]+)`")
# ``title <target>``, Sphinx's explicit-title form.
_EXPLICIT = re.compile(r"^(?P<title>.+?)\s*<(?P<target>[^<>]+)>$")
# Outside modules a docstring may name in full without importing them.
_OUTSIDE = ("np", "numpy", "torch", "sklearn", "scipy", "pin", "pinocchio", "gymnasium", "ray")

# The words of a numpydoc type ("ndarray of shape (n, 3) or None", "dict of str to float").
_TYPE_WORDS = {
    "or", "of", "and", "to", "in", "shape", "none", "optional", "default", "same", "as",
    "like", "array", "array-like", "ndarray", "numpy", "structured", "tensor", "int",
    "float", "str", "bool", "bytes", "list", "tuple", "dict", "set", "sequence", "mapping",
    "iterable", "callable", "path", "path-like", "object", "any", "type", "generator",
    "iterator", "number", "scalar", "integer", "string", "function", "mean", "len", "two",
    "-", "->",
}  # fmt: skip
_NAME_LIKE = re.compile(r"[A-Z]\w*(\.\w+)*|\w+(\.\w+)+|n_\w+|\d+")


def _lookup(collection: Any, path: str) -> griffe.Object | None:
    try:
        obj = collection.get_member(path)
    except (KeyError, ValueError, griffe.AliasResolutionError, griffe.CyclicAliasError):
        return None
    try:
        return obj.final_target if isinstance(obj, griffe.Alias) else obj
    except (griffe.AliasResolutionError, griffe.CyclicAliasError):
        return None


def _resolve(obj: griffe.Object, target: str, collection: Any) -> tuple[str | None, bool]:
    """(canonical path, True) for a robomodel object, (None, True) for an outside one,
    (None, False) for a name that does not resolve."""
    head, _, rest = target.partition(".")
    if head in ("self", "cls"):
        head, _, rest = rest.partition(".")
    path = target if head == "robomodel" else None
    scope: griffe.Object | None = obj
    while path is None and scope is not None:
        try:
            found = scope.resolve(head)
        except griffe.NameResolutionError:
            scope = scope.parent
            continue
        path = f"{found}.{rest}" if rest else found
    if path is None:
        return None, head in _OUTSIDE
    if not path.startswith("robomodel"):
        return None, True
    found_obj = _lookup(collection, path)
    return (found_obj.path, True) if found_obj is not None else (None, False)


def _is_private(path: str) -> bool:
    return any(p.startswith("_") and not p.startswith("__") for p in path.split("."))


def _roles_to_links(obj: griffe.Object, text: str, collection: Any, linked: set[str]) -> str:
    def replace(match: re.Match[str]) -> str:
        body = match["body"].strip()
        explicit = _EXPLICIT.match(body)
        if explicit:
            title, target = explicit["title"], explicit["target"]
        else:
            target = body.lstrip("~")
            title = target.rsplit(".", 1)[-1] if body.startswith("~") else target
        # ``.name`` asks Sphinx to search; ``name()`` is written for the reader.
        target = target.lstrip(".").removesuffix("()")
        if match["role"] in ("func", "meth") and not title.endswith(")"):
            title = f"{title}()"
        path, known = _resolve(obj, target, collection)
        if path is not None:
            linked.add(path)
        if path is not None and _is_private(path):
            # A private object is rendered only where a page names it (Standardised).
            return f'<autoref identifier="{path}" optional><code>{title}</code></autoref>'
        if path is not None:
            return f"[`{title}`][{path}]"
        if known:
            return f"`{title}`"
        return f"[`{title}`][{target}]"

    return _MATH.sub(r"`\g<body>`", _ROLE.sub(replace, text))


def _fence_doctests(text: str) -> str:
    """Fence each ``>>>`` block outside an Examples section (griffe parses those itself)."""
    lines = text.split("\n")
    out: list[str] = []
    section = ""
    i = 0
    while i < len(lines):
        line = lines[i]
        if i + 1 < len(lines) and re.fullmatch(r"\s*-{3,}\s*", lines[i + 1]) and line.strip():
            section = line.strip().lower()
        if section != "examples" and line.lstrip().startswith(">>>"):
            indent = line[: len(line) - len(line.lstrip())]
            out.append(f"{indent}```pycon")
            while i < len(lines) and lines[i].strip():
                out.append(lines[i])
                i += 1
            out.append(f"{indent}```")
            continue
        out.append(line)
        i += 1
    return "\n".join(out)


def _type_like(text: str) -> bool:
    s = text
    for _ in range(3):  # nested groups: shapes, choices, generics, quoted names
        s = re.sub(r"\([^()]*\)|\{[^{}]*\}|[\[(][^\[\]()]*[\])]|'[^']*'|\"[^\"]*\"", " ", s)
    if re.search(r"[;`=]|[.:]\s|[.,]$", s):
        return False
    for word in re.findall(r"[^\s,|()]+", s):
        w = word.lower()
        if w in _TYPE_WORDS or w.removesuffix("s") in _TYPE_WORDS or _NAME_LIKE.fullmatch(word):
            continue
        return False
    return True


def _signature_annotation(obj: griffe.Object, names: str) -> Any:
    func = obj.members.get("__init__") if obj.is_class else obj
    if func is None or not func.is_function:
        return None
    first = names.split(",")[0].strip().lstrip("*")
    try:
        return func.parameters[first].annotation
    except KeyError:
        return None


_KIND = griffe.DocstringSectionKind
_PARAMETERS = (_KIND.parameters, _KIND.other_parameters)
_NAMED = (*_PARAMETERS, _KIND.attributes, _KIND.returns, _KIND.yields, _KIND.raises)


def _prose_on_name_line(obj: griffe.Object) -> None:
    for section in obj.docstring.parsed:
        if section.kind not in _NAMED:
            continue
        for item in section.value:
            text = None if item.annotation is None else str(item.annotation)
            if not text or _type_like(text):
                continue
            if section.kind is _KIND.raises and " : " in text:
                # ``ConfigError : when ...`` on one line.
                item.annotation, text = text.split(" : ", 1)
            elif section.kind in _PARAMETERS:
                item.annotation = _signature_annotation(obj, item.name)
            else:
                item.annotation = None
            item.description = f"{text} {item.description}".strip()


def _lazy_exports(module: griffe.Module) -> None:
    table = module.members.get("_LAZY")
    if table is None or table.is_alias or table.value is None:
        return
    try:
        lazy = ast.literal_eval(str(table.value))
    except (ValueError, SyntaxError):
        return
    for name, source in lazy.items():
        if name not in module.members:
            # As an import: rendered where it is defined, like any other re-export.
            module.imports[name] = f"{source}.{name}"
            module.set_member(name, griffe.Alias(name, f"{source}.{name}", parent=module))


def _hide_reexports(package: griffe.Module) -> None:
    for member in package.members.values():
        if member.is_alias and member.target_path.startswith(f"{package.path}."):
            member.public = False


class Numpydoc(griffe.Extension):
    """Sphinx roles as links, lazy exports as aliases, prose on name lines as descriptions."""

    def on_package(self, *, pkg: griffe.Module, loader: griffe.GriffeLoader, **kwargs: Any) -> None:
        if pkg.name != "robomodel":
            return
        # Parsing needs the dataclasses' __init__ (their fields are documented as
        # Parameters), which griffe's own extension adds after this one; it skips a class
        # that has one, so running it twice changes nothing.
        griffe.DataclassesExtension().on_package(pkg=pkg)
        objects: list[griffe.Object] = []
        stack: list[griffe.Object] = [pkg]
        while stack:
            obj = stack.pop()
            objects.append(obj)
            stack.extend(m for m in obj.members.values() if not m.is_alias)
        for obj in objects:
            if obj.is_module:
                _lazy_exports(obj)
                if obj.is_init_module:
                    _hide_reexports(obj)
        linked: set[str] = set()
        for obj in objects:
            if obj.docstring is None:
                continue
            if ":" in obj.docstring.value:
                obj.docstring.value = _roles_to_links(
                    obj, obj.docstring.value, loader.modules_collection, linked
                )
            if ">>>" in obj.docstring.value:
                obj.docstring.value = _fence_doctests(obj.docstring.value)
            _prose_on_name_line(obj)
        for obj in objects:
            if (
                obj.is_attribute
                and "instance-attribute" in obj.labels
                and obj.docstring is None
                and obj.path not in linked
                and obj.parent is not None
            ):
                obj.parent.del_member(obj.name)
