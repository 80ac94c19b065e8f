"""How an FMU instance loads the ``cbh_exu`` of its own resources (both FMI front ends).

The FMU's entry points (``CurvedBeamHopper.py``, FMI 2.0; ``CurvedBeamHopperFmi3.py``, FMI 3.0)
execute this file from the FMU's resources once per process and content (as the module
``_cbh_loader_<hash of the file>``) and call :func:`load_package` for every instance.

Why the package is loaded this way
----------------------------------
pythonfmu imports the entry file once per process (as a module named after it) and then creates
every instance from that class, whatever FMU file and resources folder the instance came from;
hosts extract each FMU into a temporary folder that they delete when the instance is freed. A
package imported as ``cbh_exu`` from the first instance's folder would be reused by every later
instance and would fail as soon as a submodule is imported lazily after that folder is gone
(``ModuleNotFoundError: cbh_exu.beams.ancf``). So each instance loads the ``cbh_exu`` of its
*own* resources: all of its source files are read into memory and imported under a private name
derived from their content (``_cbh_fmu_<hash>``). Instances of the same FMU share one copy; FMUs
built from different code each run their own; no file is read after instantiation; a ``cbh_exu``
the host may have imported itself is never touched.
"""

from __future__ import annotations

import hashlib
import importlib.abc
import importlib.util
import sys
from pathlib import Path
from typing import Any

_PREFIX = "_cbh_fmu_"


class InMemoryPackage(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Imports a package's modules from sources read once into memory, under a private name."""

    def __init__(self, name: str, sources: dict[str, tuple[bytes, str, bool]]):
        self.name = name
        self.sources = sources  # module name -> (source, file name, is package)

    def find_spec(self, fullname: str, path: Any = None, target: Any = None):
        entry = self.sources.get(fullname)
        if entry is None:
            return None
        return importlib.util.spec_from_loader(fullname, self, origin=entry[1],
                                               is_package=entry[2])

    def create_module(self, spec):
        return None

    def exec_module(self, module) -> None:
        source, filename, _ = self.sources[module.__name__]
        module.__file__ = filename
        exec(compile(source, filename, "exec", dont_inherit=True), module.__dict__)  # noqa: S102


def missing_module_hint(exc: ImportError, resources: Path) -> str:
    """One line for a host Python that lacks a package the FMU needs: which one, and how to
    install it (the FMU's ``requirements.txt`` line for it)."""
    name = (exc.name or "").split(".")[0] or str(exc)
    spec = name
    req = resources / "requirements.txt"
    try:
        for line in req.read_text().splitlines():
            text = line.split("#")[0].strip()
            if text and text.lower().replace("-", "_").startswith(name.lower()):
                spec = text
                break
    except OSError:
        pass
    version = ".".join(map(str, sys.version_info[:3]))
    why = str(exc).replace("'", "").replace('"', "")  # the hint travels inside a repr()
    return (f"CurvedBeamHopper needs the Python package {name} in the host's Python"
            f" ({sys.executable or 'embedded'}, {version}), which cannot import it ({why}):"
            f" install the FMU's requirements into that Python with `pythonfmu deploy -f"
            f" <the .fmu>` (`pythonfmu3 deploy` for the FMI 3.0 FMU) or `pip install {spec}`"
            f" (all of them: resources/requirements.txt)")


def load_package(root: Path):
    """The FMU's slave module ``cbh_exu.fmu.slave`` of the package in folder ``root`` (the
    FMU's ``resources/cbh_exu``), imported from memory under the name
    ``_cbh_fmu_<sha256 of its sources>`` (once per content and process).

    An ImportError (a missing third-party package such as exudyn) becomes one whose message is
    :func:`missing_module_hint`.
    """
    files = sorted(p for p in root.rglob("*.py") if "__pycache__" not in p.parts)
    if not files:
        raise ImportError(f"no Python package in {root}")
    digest = hashlib.sha256()
    raw = []
    for path in files:
        rel = path.relative_to(root).as_posix()
        data = path.read_bytes()
        digest.update(rel.encode() + b"\0" + data + b"\0")
        raw.append((rel, data, str(path)))
    name = _PREFIX + digest.hexdigest()[:16]
    try:
        if name not in sys.modules:
            sources = {}
            for rel, data, filename in raw:
                parts = rel[:-3].split("/")
                is_pkg = parts[-1] == "__init__"
                if is_pkg:
                    parts = parts[:-1]
                sources[".".join([name, *parts])] = (data, filename, is_pkg)
            sys.meta_path.append(InMemoryPackage(name, sources))
            importlib.import_module(name)
        return importlib.import_module(name + ".fmu.slave")
    except ImportError as exc:
        if (exc.name or "").startswith(_PREFIX):
            raise
        raise ImportError(missing_module_hint(exc, root.parent), name=exc.name) from None

