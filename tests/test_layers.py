"""The package's layout (README: Layout): the import-linter contract of pyproject.toml, no
import circles, no module over 600 lines, and a negative control for each check.

The contract lists the layers top to bottom; a module may import from its own layer and the
layers below, and siblings written ``a | b`` must not import each other. grimp, which
import-linter builds on, gives the import graph for the circle test.
"""

import sys
from pathlib import Path

import grimp
import pytest
from importlinter.cli import lint_imports

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("verify", "proofs")
MAX_MODULE_LINES = 600


def _graph():
    sys.path.insert(0, str(ROOT))
    try:
        return grimp.build_graph(*PACKAGES, cache_dir=None)
    finally:
        sys.path.remove(str(ROOT))


@pytest.fixture(scope="module")
def graph():
    return _graph()


def _contract(tmp_path, layers):
    config = tmp_path / "contract.toml"
    rows = ",\n".join(f'    "{layer}"' for layer in layers)
    config.write_text(f'[tool.importlinter]\nroot_packages = ["verify", "proofs"]\n\n'
                      f'[[tool.importlinter.contracts]]\nname = "test"\ntype = "layers"\n'
                      f'layers = [\n{rows},\n]\n')
    return str(config)


def test_the_layering_contract_is_kept(monkeypatch):
    monkeypatch.chdir(ROOT)
    assert lint_imports(config_filename="pyproject.toml", no_cache=True) == 0


def test_a_reversed_layering_is_refused(tmp_path, monkeypatch):
    # negative control: the claims import the certified numerics, so claims below certify breaks
    monkeypatch.chdir(ROOT)
    assert lint_imports(config_filename=_contract(tmp_path, ["verify.certify", "verify.claims"]),
                        no_cache=True) == 1


def test_independent_siblings_are_checked(tmp_path, monkeypatch):
    # negative control for '|': the runs import proofs, so they cannot be independent siblings
    monkeypatch.chdir(ROOT)
    assert lint_imports(config_filename=_contract(tmp_path, ["verify.runs | proofs"]),
                        no_cache=True) == 1


def strongly_connected(graph, modules):
    """Tarjan's strongly connected components of the import graph restricted to ``modules``."""
    index, low, on_stack, stack, found = {}, {}, set(), [], []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.find_modules_directly_imported_by(v) & modules):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            found.append(component)

    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 10 * len(modules)))
    try:
        for v in sorted(modules):
            if v not in index:
                visit(v)
    finally:
        sys.setrecursionlimit(limit)
    return found


def circles(graph):
    modules = set(graph.modules)
    return [c for c in strongly_connected(graph, modules) if len(c) > 1]


def test_no_import_circles(graph):
    assert circles(graph) == []


def test_a_circle_is_found(graph):
    # negative control: one arrow back up (core importing the claims) closes a circle
    graph.add_import(importer="verify.core.errors", imported="verify.claims", line_number=1,
                     line_contents="import verify.claims")
    try:
        found = circles(graph)
        assert found and any("verify.core.errors" in c and "verify.claims" in c for c in found)
    finally:
        graph.remove_import(importer="verify.core.errors", imported="verify.claims")


def module_lengths():
    return {path.relative_to(ROOT).as_posix(): len(path.read_text().splitlines())
            for package in PACKAGES for path in (ROOT / package).rglob("*.py")}


def test_no_module_over_600_lines():
    lengths = module_lengths()
    assert len(lengths) > 50  # the walk found the package
    assert {p: n for p, n in lengths.items() if n > MAX_MODULE_LINES} == {}


def test_the_claim_order_names_every_claim_once():
    import proofs
    from verify import claims

    registered = list(claims.load_all())
    assert sorted(proofs.CLAIM_ORDER) == sorted(registered)
    assert registered == list(proofs.CLAIM_ORDER)


def test_order_registry_moves_the_named_claims_first(monkeypatch):
    from verify import claims

    monkeypatch.setattr(claims, "REGISTRY", {"a": 1, "b": 2, "c": 3})
    claims.order_registry(("c", "a"))
    assert list(claims.REGISTRY) == ["c", "a", "b"]
