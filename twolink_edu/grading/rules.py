"""The first pass over an answer's source: what graded answers may not import, call or reach (fast, for clear
messages; in the sandbox the package is not there to run, whatever the source says)."""

from __future__ import annotations

import ast

from twolink_edu.grading.notebook import Question

FORBIDDEN_MODULES = frozenset(
    "os sys importlib ctypes subprocess multiprocessing inspect gc signal socket pty shutil pathlib builtins "
    "threading asyncio io marshal pickle runpy site sysconfig code codeop types".split()
)
"""Modules graded code may not import: none of the exercises needs them, and with them an answer could reach past
its own process (start processes, write the grader's files, read the package's code, forge replies)."""
FORBIDDEN_CALLS = frozenset({"exec", "eval", "compile", "__import__", "open", "breakpoint", "globals", "vars"})
FORBIDDEN_ATTRIBUTES = frozenset(
    "__wrapped__ __closure__ __code__ __globals__ __builtins__ __subclasses__ __bases__ __mro__ __dict__ "
    "__getattribute__ __reduce__ __reduce_ex__ __loader__ __spec__ __import__ f_back f_globals f_locals gi_frame "
    "tb_frame cell_contents".split()
)


def _seeds_of(stmt: ast.stmt) -> str | None:
    """What in one top-level statement makes it suspect: a package import, a forbidden module, call or attribute."""
    for node in ast.walk(stmt):
        if isinstance(node, ast.Import):
            for a in node.names:
                root = a.name.split(".")[0]
                if root == "twolink_edu":
                    return f"the package's {a.name}"
                if root in FORBIDDEN_MODULES:
                    return f"`import {a.name}`"
        elif isinstance(node, ast.ImportFrom):
            root = (node.module or "").split(".")[0]
            if root == "twolink_edu":
                return f"the package's {node.module}.{', '.join(a.name for a in node.names)}"
            if root in FORBIDDEN_MODULES:
                return f"`from {node.module} import ...`"
        elif isinstance(node, ast.Name) and node.id in FORBIDDEN_CALLS:
            return f"`{node.id}`"
        elif isinstance(node, ast.Attribute) and node.attr in FORBIDDEN_ATTRIBUTES:
            return f"`.{node.attr}`"
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and "twolink" in node.value:
            return "a string naming the package"
    return None


def _bound_names(stmt: ast.stmt) -> set[str]:
    """The names a top-level statement binds: a def or class, assignment targets, import aliases, loop targets."""
    if isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
        return {stmt.name}
    if isinstance(stmt, (ast.Import, ast.ImportFrom)):
        return {(a.asname or a.name).split(".")[0] for a in stmt.names}
    targets: list[ast.AST] = []
    if isinstance(stmt, ast.Assign):
        targets = list(stmt.targets)
    elif isinstance(stmt, (ast.AnnAssign, ast.AugAssign, ast.For)):
        targets = [stmt.target]
    elif isinstance(stmt, ast.With):
        targets = [item.optional_vars for item in stmt.items if item.optional_vars is not None]
    return {n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name)}


def package_use(sources: list[str], questions: list[Question]) -> dict[str, str]:
    """Questions whose answer uses the package or a forbidden construct, from the notebook's source: ``{q: reason}``.

    A top-level statement that imports from ``twolink_edu``, imports a module of
    :data:`FORBIDDEN_MODULES`, or uses a call of :data:`FORBIDDEN_CALLS` or an attribute of
    :data:`FORBIDDEN_ATTRIBUTES` taints every name it binds or refers to; so does any statement
    that refers to a tainted name (the closure).  An answer that is tainted scores 0.  Such code
    elsewhere in the notebook costs nothing by itself (a cell that kills its process is only
    skipped); what it could do outside the answers is the :class:`FileGuard`'s and the
    process-tree kill's to undo.
    """
    statements: list[tuple[ast.stmt, set[str], set[str]]] = []  # (statement, names it binds, names it refers to)
    modules: set[str] = set()  # names bound by imports (np, ...): referring to one taints nothing by itself
    for source in sources:
        try:
            tree = ast.parse(source)
        except (SyntaxError, ValueError):
            continue
        for stmt in tree.body:
            refs = {n.id for n in ast.walk(stmt) if isinstance(n, ast.Name)}
            bound = _bound_names(stmt)
            if isinstance(stmt, (ast.Import, ast.ImportFrom)):
                modules |= bound
            statements.append((stmt, bound, refs))
    tainted: dict[str, str] = {}

    def taint(bound: set[str], refs: set[str], why: str) -> list[str]:
        targets = bound or (refs - modules)  # a statement that binds nothing (a call) taints what it touches
        new = sorted(n for n in targets if n not in tainted)
        for name in new:
            tainted[name] = why
        return new

    readers: dict[str, list[int]] = {}  # name -> the statements that refer to it (and do not bind it)
    for k, (_, bound, refs) in enumerate(statements):
        for name in refs - bound:
            readers.setdefault(name, []).append(k)
    work: list[str] = []
    for stmt, bound, refs in statements:
        seed = _seeds_of(stmt)
        if seed is not None:
            work += taint(bound, refs, seed)
    while work:  # the closure: what refers to a tainted name is tainted; each name is passed on once (linear)
        name = work.pop()
        for k in readers.get(name, ()):
            _, bound, refs = statements[k]
            work += taint(bound, refs, tainted[name])
    flagged = {}
    for q in questions:
        for answer in q.answers:
            if answer in tainted:
                flagged[q.name] = f"`{answer}` uses {tainted[answer]}, which graded answers may not use"
    return flagged
