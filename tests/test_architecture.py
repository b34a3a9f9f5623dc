"""The package's shape: no import circle, short functions in the learners, short textbook loops, no stray state."""

import ast
import inspect
from pathlib import Path

import gymnasium as gym
import pytest

import twolink_edu

PACKAGE = Path(twolink_edu.__file__).parent


def _module(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    """Each module of the package -> the package's modules it imports anywhere in it (in functions too)."""
    modules = {_module(p): p for p in PACKAGE.rglob("*.py")}
    graph = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join([*up, base] if base else up)
                found |= {f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names}
            elif isinstance(node, ast.Import):
                found |= {a.name for a in node.names}
        graph[name] = {m for m in found if m in modules and m != name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index, low, stack, on, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while not component or component[-1] != v:
                component.append(stack.pop())
                on.discard(component[-1])
            if len(component) > 1:
                found.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_the_package_has_no_import_circle():
    graph = import_graph()
    assert "twolink_edu.book.verdicts" in graph["twolink_edu.book.report"]  # the graph sees the imports
    assert not cycles(graph), cycles(graph)


def test_the_circle_check_finds_a_circle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def _functions(path: Path):
    def walk(body, prefix):
        for node in body:
            if isinstance(node, ast.ClassDef):
                yield from walk(node.body, f"{prefix}{node.name}.")
            elif isinstance(node, ast.FunctionDef):
                yield f"{prefix}{node.name}", node.end_lineno - node.lineno + 1

    yield from walk(ast.parse(path.read_text()).body, "")


def test_no_function_of_the_learners_is_longer_than_60_lines():
    long = [(p.name, f, n) for p in sorted((PACKAGE / "algos").glob("*.py")) for f, n in _functions(p) if n > 60]
    assert not long, long


@pytest.mark.parametrize("learner", ["ddpg", "ppo", "a3c"])
def test_the_textbook_loop_the_book_prints_is_at_most_30_lines(learner):
    import importlib

    module = importlib.import_module(f"twolink_edu.algos.{learner}")
    lines = inspect.getsource(module.textbook_train).splitlines()
    assert len(lines) <= 30, f"{learner}.textbook_train has {len(lines)} lines"


def test_a_stacks_attribute_of_no_declared_kind_is_refused_when_agents_are_selected():
    """DDPG.select splits every attribute by its kind; one added without a kind cannot end up shared by agents."""
    from twolink_edu.algos import ddpg

    stack = ddpg.DDPG(4, gym.spaces.Box(-1.0, 1.0, (2,)), ddpg.Config(hidden_sizes=(8,)), seed=[0, 1])
    stack.select(1)  # every attribute it has is of a kind
    stack.scratch = {"buffer": [1, 2]}  # a new attribute, of no kind
    with pytest.raises(TypeError, match="'scratch'"):
        stack.select(1)


def rooms(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """The import graph between the package's rooms: a top-level module, or a folder (``envs``, ``algos``, ...)."""
    room = {m: ".".join(m.split(".")[:2]) for m in graph}
    out: dict[str, set[str]] = {r: set() for r in room.values()}
    for a, imported in graph.items():
        out[room[a]] |= {room[b] for b in imported if room[b] != room[a]}
    return out


UPSTAIRS = {"twolink_edu.book", "twolink_edu.grading", "twolink_edu.cli", "twolink_edu.__main__"}
"""The rooms that use the library (the book's support code, the grader, the command line); none of the library's
rooms imports them."""


def test_no_arrow_runs_back_up_between_rooms():
    """The library's rooms never import the book, the grader or the command line (stored runs do not ask the book
    for figure names), and no two rooms import each other, even through others (``dynamics`` and ``envs``)."""
    graph = rooms(import_graph())
    assert not cycles(graph), cycles(graph)
    up = {r: sorted(graph[r] & UPSTAIRS) for r in graph if r not in UPSTAIRS and graph[r] & UPSTAIRS}
    assert not up, up
    assert cycles(rooms({"twolink_edu.a.x": {"twolink_edu.b.y"}, "twolink_edu.b.y": {"twolink_edu.a.z"},
                         "twolink_edu.a.z": set()})) == [["twolink_edu.a", "twolink_edu.b"]]  # fmt: skip
