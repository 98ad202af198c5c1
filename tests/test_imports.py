"""The package's import graph: acyclic, with every import of the package's own modules at the
top of a module (none inside a function, where it would hide a cycle)."""

import ast
import pathlib

import inforl_jax

PKG = pathlib.Path(inforl_jax.__file__).parent


def _module_name(path: pathlib.Path) -> str:
  rel = path.relative_to(PKG.parent).with_suffix("")
  parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
  return ".".join(parts)


def _own_imports(node: ast.AST, modules: set[str]) -> set[str]:
  """The package modules an import statement names (`from inforl_jax import x` names
  `inforl_jax.x` where that is a module)."""
  found = set()
  if isinstance(node, ast.Import):
    found = {a.name for a in node.names}
  elif isinstance(node, ast.ImportFrom) and node.module:
    found = {node.module} | {f"{node.module}.{a.name}" for a in node.names}
  return {m for m in found if m in modules}


def _graph():
  files = {_module_name(p): p for p in PKG.rglob("*.py")}
  modules = set(files)
  graph, nested = {}, []
  for name, path in files.items():
    tree = ast.parse(path.read_text())
    top = set()
    for node in tree.body:
      top |= _own_imports(node, modules)
    graph[name] = top - {name}
    for fn in ast.walk(tree):
      if isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
        for node in ast.walk(fn):
          if _own_imports(node, modules):
            nested.append(f"{name}.{fn.name}")
  return graph, nested


def test_no_function_local_imports_of_the_package():
  _, nested = _graph()
  assert nested == []


def test_import_graph_has_no_cycle():
  graph, _ = _graph()

  # A package imports its submodules only through its __init__; a submodule importing its own
  # package's __init__ is the usual Python layout, not a cycle to report.
  def deps(m):
    return {d for d in graph[m] if not m.startswith(d + ".")}

  state: dict[str, int] = {}
  stack: list[str] = []

  def visit(m):
    state[m] = 1
    stack.append(m)
    for d in deps(m):
      if state.get(d) == 1:
        raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(d) :] + [d]))
      if d not in state:
        visit(d)
    stack.pop()
    state[m] = 2

  for m in sorted(graph):
    if m not in state:
      visit(m)
