"""The key of the compiled-kernel cache (effects/compiled.py): it changes with every module
whose source the kernels depend on, and only with those."""

import ast
import shutil
from pathlib import Path

from crepe_model.effects.compiled import KERNEL_DECORATOR, PACKAGE, compiled_code, source_tree_hash

KERNEL_DECORATORS = {"kernel", "inline_kernel", "vector_kernel", "loop_kernel"}


def package_copy(tmp_path: Path, name: str) -> Path:
    """A copy of the package's modules under ``tmp_path/name``."""
    return Path(shutil.copytree(PACKAGE, tmp_path / name / "crepe_model",
                                ignore=shutil.ignore_patterns("__pycache__", "data")))


def edited(package: Path, module: str, old: str, new: str) -> Path:
    """``package`` with ``old`` replaced by ``new`` in ``module`` (which must hold it)."""
    path = package / module
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    return package


def test_ledger_edit_changes_compiled_code_hash(tmp_path):
    """Every force kernel reads its ledger slot from ledger.py (no kernel of its own), and numba
    freezes the index into the compiled code: a warm cache must not survive an edit there."""
    same = package_copy(tmp_path, "same")
    moved = edited(package_copy(tmp_path, "moved"), "effects/ledger.py",
                   "DISSIPATED_AXIAL = 2", "DISSIPATED_AXIAL = 3")
    assert source_tree_hash(same) == source_tree_hash(PACKAGE)
    assert source_tree_hash(moved) != source_tree_hash(same)


def test_edit_outside_compiled_code_keeps_hash(tmp_path):
    """simulate.py defines no kernel and no kernel reads its globals: the cache is kept (the
    every-module hash of results and checkpoints still changes)."""
    same = package_copy(tmp_path, "same")
    moved = package_copy(tmp_path, "moved")
    with open(moved / "simulate.py", "a") as module:
        module.write("\nEDITED = True\n")
    assert PACKAGE / "simulate.py" not in compiled_code()
    assert source_tree_hash(moved) == source_tree_hash(same)
    assert source_tree_hash(moved, every_module=True) != source_tree_hash(same, every_module=True)


def imported_from(module: Path, tree: ast.Module) -> dict[str, tuple[Path, str | None]]:
    """Names bound by the module-level package imports of ``module``: name -> (the source
    file, the name there; None when the name is that module itself)."""
    bound = {}
    for node in tree.body:
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level:
            base = module.parents[node.level - 1]
        elif (node.module or "").split(".")[0] == PACKAGE.name:
            base = PACKAGE.parent
        else:
            continue  # numpy, numba, the standard library
        source = base.joinpath(*node.module.split(".")) if node.module else base
        for alias in node.names:
            name = alias.asname or alias.name
            if (source / f"{alias.name}.py").exists():
                bound[name] = (source / f"{alias.name}.py", None)
            elif source.with_suffix(".py").exists():
                bound[name] = (source.with_suffix(".py"), alias.name)
            else:
                bound[name] = (source / "__init__.py", alias.name)
    return bound


def sources_of(module: Path, name: str | None) -> list[Path]:
    """The modules ``name`` of ``module`` comes from: the module, then the modules it is
    imported from, re-export after re-export."""
    chain = [module]
    while name is not None:
        bound = imported_from(module, ast.parse(module.read_text()))
        if name not in bound:
            break
        module, name = bound[name]
        chain.append(module)
    return chain


def test_kernels_read_globals_only_from_compiled_code():
    """Every package name a kernel body reads through an import (a helper, a constant, a
    module such as ``ledger``) is defined in a module the hash covers: otherwise an edit
    there would leave the cached kernel with the old value."""
    covered = set(compiled_code())
    kernel_modules = [p for p in sorted(PACKAGE.rglob("*.py"))
                      if KERNEL_DECORATOR.search(p.read_bytes())]
    assert PACKAGE / "integrator.py" in kernel_modules
    read = set()
    for module in kernel_modules:
        tree = ast.parse(module.read_text())
        bound = imported_from(module, tree)
        for function in tree.body:
            if not (isinstance(function, ast.FunctionDef)
                    and any(isinstance(d, ast.Name) and d.id in KERNEL_DECORATORS
                            for d in function.decorator_list)):
                continue
            for node in ast.walk(function):
                if isinstance(node, ast.Name) and node.id in bound:
                    for source in sources_of(*bound[node.id]):
                        read.add(source)
                        assert source in covered, (
                            f"{module.name}:{function.name} reads {node.id} from "
                            f"{source.relative_to(PACKAGE)}, which source_tree_hash skips")
    assert PACKAGE / "effects/ledger.py" in read  # the check sees the ledger's slot indices
