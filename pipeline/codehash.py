"""Which code a workflow stage runs, derived from the code itself, and its hash (docs/design.md 6, "Reruns").

A *stage* is named by its stage file ``<dir>/stages/<stage>-<digest>.yaml``; the stage's rules are the Snakemake
rules (``Snakefile``, ``rules/*.smk``) that read that file (their inputs name it as ``P.stage(dir, "<stage>")``,
``M.stage("<stage>")`` or ``<stage>_stage(...)``), and its *verbs* are the ``hotspots`` verbs those rules' shell
commands call. A verb's code is its handler in ``pipeline/cli.py`` (with the ``cli`` functions it calls and
``main``, which loads the config) plus the import closure of every ``pipeline``/``solver`` module those functions
import, module-level and function-level imports alike, with the packages' ``__init__.py``.
The hash of a stage is sha256 over (relative path, bytes) of those files and the source text of those
``cli`` functions, so an edit anywhere in the code a stage runs reruns it, and an edit elsewhere (another
verb's handler, a help text, a module the stage never imports) does not.

Nothing is imported: everything is read from the files under ``root`` (a copy of the repository hashes the same
as the repository when the files are equal).
"""
from __future__ import annotations

import ast
import hashlib
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("pipeline", "solver")
_RULE = re.compile(r"^[ \t]*(?:rule|checkpoint)\s+\w+\s*:", re.M)
#: how a rule names its stage file: ``P.stage(w.pdir, "chunk")``, ``M.stage("mlmc")``, ``convergence_stage(...)``
_STAGE_FILE = re.compile(r"\.stage\([^()]*?\"(\w+)\"\s*\)|\b(\w+)_stage\(")
_VERB = re.compile(r"\bhotspots ([a-z][a-z-]*)")
_VERB_BUILDERS = ("_verb", "_files_to_one")


def workflow_files(root: Path = ROOT) -> list[Path]:
    """The Snakefile and the rule files it includes."""
    return [root / "Snakefile", *sorted((root / "rules").glob("*.smk"))]


def stage_verbs(root: Path = ROOT) -> dict[str, tuple[str, ...]]:
    """{stage: the hotspots verbs of the rules that read its stage file}, from the workflow's rule texts."""
    texts = tuple((str(path), path.read_text()) for path in workflow_files(root) if path.is_file())
    if texts not in _STAGE_VERBS:
        _STAGE_VERBS[texts] = _stage_verbs(texts)
    return dict(_STAGE_VERBS[texts])


#: {the workflow files' (path, text) pairs: stage_verbs}, like _IMPORTS below: a Snakefile parse hashes every stage
_STAGE_VERBS: dict[tuple, dict[str, tuple[str, ...]]] = {}


def _stage_verbs(texts) -> dict[str, tuple[str, ...]]:
    out: dict[str, set[str]] = {}
    for _, text in texts:
        starts = [m.start() for m in _RULE.finditer(text)] + [len(text)]
        for a, b in zip(starts, starts[1:]):
            block = text[a:b]
            verbs = set(_VERB.findall(block))
            for stage in {a or b for a, b in _STAGE_FILE.findall(block)}:
                out.setdefault(stage, set()).update(verbs)
    return {s: tuple(sorted(v)) for s, v in sorted(out.items())}


def _module_file(name: str, root: Path) -> Path | None:
    base = root.joinpath(*name.split("."))
    for p in (base.with_suffix(".py"), base / "__init__.py"):
        if p.is_file():
            return p
    return None


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(nodes, path: Path, root: Path) -> set[str]:
    """Module names (in PACKAGES, existing under root) imported by the import statements among ``nodes``."""
    here = _module_name(path, root)
    package = here if path.name == "__init__.py" else here.rpartition(".")[0]
    out = set()
    for n in nodes:
        if isinstance(n, ast.Import):
            out.update(a.name for a in n.names)
        elif isinstance(n, ast.ImportFrom):
            if n.level:
                base = package.split(".")
                base = ".".join(base[: len(base) - (n.level - 1)])
                mod = f"{base}.{n.module}" if n.module else base
            else:
                mod = n.module or ""
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in n.names)  # `from pkg import module`
    found = set()
    for m in out:
        if m.split(".")[0] in PACKAGES and _module_file(m, root) is not None:
            found.add(m)
    return found


#: {(path, root, bytes): the modules that file imports}: a Snakefile parse hashes every stage, and the stages share
#: most modules; keyed by the bytes, so an edited file is parsed again
_IMPORTS: dict[tuple[str, str, bytes], frozenset[str]] = {}


def _module_imports(path: Path, root: Path) -> frozenset[str]:
    data = path.read_bytes()
    key = (str(path), str(root), data)
    if key not in _IMPORTS:
        _IMPORTS[key] = frozenset(_imports(ast.walk(ast.parse(data)), path, root))
    return _IMPORTS[key]


def _with_parents(names: set[str]) -> set[str]:
    out = set()
    for m in names:
        parts = m.split(".")
        out.update(".".join(parts[:k]) for k in range(1, len(parts) + 1))
    return out


def module_closure(names: set[str], root: Path = ROOT) -> set[str]:
    """Every module reachable from ``names`` through imports (any level of the file), parents included."""
    seen: set[str] = set()
    todo = sorted(_with_parents(names))
    while todo:
        m = todo.pop()
        if m in seen:
            continue
        seen.add(m)
        path = _module_file(m, root)
        if path is None:
            continue
        new = _with_parents(_module_imports(path, root)) - seen
        todo.extend(sorted(new))
    return seen


#: {(path, text) of pipeline/cli.py: what _cli returns}, parsed once per process and file content (read only)
_CLI: dict[tuple[str, str], tuple] = {}


def _cli(root: Path):
    path = root / "pipeline" / "cli.py"
    text = path.read_text()
    key = (str(path), text)
    if key not in _CLI:
        _CLI[key] = _parse_cli(path, text)
    return _CLI[key]


def _parse_cli(path: Path, text: str):
    tree = ast.parse(text)
    functions = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    handlers = {}
    for n in ast.walk(tree):
        if (isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id in _VERB_BUILDERS
                and len(n.args) >= 3 and isinstance(n.args[1], ast.Constant) and isinstance(n.args[2], ast.Name)):
            handlers[n.args[1].value] = n.args[2].id
    top = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
    return path, text, functions, handlers, top


def verb_code(verbs, root: Path = ROOT) -> tuple[list[str], set[str]]:
    """(the source text of the cli functions the verbs run, the modules they import, closure included)."""
    path, text, functions, handlers, top = _cli(root)
    unknown = sorted(set(verbs) - set(handlers))
    if unknown:
        raise ValueError(f"the workflow calls hotspots verbs that pipeline/cli.py does not define: {unknown}")
    todo = ["main", *(handlers[v] for v in verbs)]
    used_not = {"_parser"}  # it names every handler; main runs only the one argparse picked
    used: set[str] = set()
    while todo:
        f = todo.pop()
        if f in used or f not in functions or f in used_not:
            continue
        used.add(f)
        todo.extend(n.id for n in ast.walk(functions[f]) if isinstance(n, ast.Name) and n.id in functions)
    nodes = list(top)
    for f in used:
        nodes.extend(ast.walk(functions[f]))
    lines = text.splitlines(keepends=True)
    sources = ["".join(lines[functions[f].lineno - 1:functions[f].end_lineno]) for f in sorted(used)]
    return sources, module_closure(_imports(nodes, path, root) | {"pipeline"}, root)


def _stage_code(stage: str, root: Path) -> tuple[tuple[str, ...], tuple[Path, ...]]:
    verbs = stage_verbs(root).get(stage)
    if not verbs:
        raise ValueError(f"no workflow rule reads the stage file of {stage!r} and calls a hotspots verb")
    sources, modules = verb_code(verbs, root)
    files = sorted({_module_file(m, root) for m in modules} - {None})
    return tuple(sources), tuple(files)


def code_files(stage: str, root: Path = ROOT) -> list[str]:
    """The repository files (relative paths) whose bytes the stage's hash covers (cli.py: its functions only)."""
    return sorted({"pipeline/cli.py", *(p.relative_to(root).as_posix() for p in _stage_code(stage, Path(root))[1])})


def code_hash(stage: str, root: Path = ROOT) -> str:
    """sha256 over the stage's cli functions and (relative path, bytes) of the files of its import closure."""
    sources, files = _stage_code(stage, Path(root))
    h = hashlib.sha256()
    for s in sources:
        h.update(s.encode() + b"\0")
    for p in files:
        if p.name == "cli.py" and p.parent.name == "pipeline":
            continue  # its functions are hashed one by one above
        h.update(p.relative_to(root).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()
