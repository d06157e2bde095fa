"""Where the compiled parts of alvap are: the shared libraries ``libalvap.so``
and ``libalvap_batch.so``, the flight-computer node ``alvap_node`` and the
codec test driver ``alvap_can_codec``. All are looked up the same way, in order:

1. the environment: ``ALVAP_LIB`` / ``ALVAP_BATCH_LIB`` (the library file, or
   a CMake build directory) and ``ALVAP_NODE`` (the node executable); programs
   are also looked up beside ``ALVAP_NODE`` and in ``ALVAP_LIB``'s build tree;
2. next to the ``harness`` package (where ``pip install`` puts them);
3. in the installed ``alvap`` distribution (for when a source checkout of
   the package, which has no compiled parts, shadows the installed one);
4. the CMake build folder ``build/`` of a source checkout.
"""

from __future__ import annotations

import ctypes
import os
from collections.abc import Iterable
from importlib import metadata
from pathlib import Path

from harness.errors import LibraryNotFound, ProgramNotFound

LIBRARY = "libalvap.so"
BATCH_LIBRARY = "libalvap_batch.so"
NODE = "alvap_node"
CODEC_DRIVER = "alvap_can_codec"

_PACKAGE = Path(__file__).resolve().parent
_CHECKOUT = _PACKAGE.parent


def _installed(name: str) -> Path | None:
    """A file of the installed distribution by its name."""
    try:
        files = metadata.files("alvap") or []
    except metadata.PackageNotFoundError:
        return None
    for f in files:
        if f.name == name:
            p = Path(str(f.locate()))
            if p.is_file():
                return p
    return None


def _build_tree(base: Path, sub: str, name: str) -> list[Path]:
    """Where a CMake build tree rooted at (or inside) ``base`` keeps ``name``."""
    return [base / name, base / sub / name, base / "firmware_c" / sub / name,
            base.parent / sub / name]


def shared_library_path(name: str = LIBRARY, env_var: str = "ALVAP_LIB",
                        sub: str = "") -> Path:
    """A shared library of the build (see the module doc): ``env_var`` (the
    file, or a CMake build directory), next to the package, the installed
    distribution, then ``build/firmware_c/<sub>`` of a checkout. Raises
    :class:`LibraryNotFound`."""
    env = os.environ.get(env_var)
    if env:
        p = Path(env)
        if p.is_dir():
            for cand in (p / name, p / "firmware_c" / sub / name):
                if cand.is_file():
                    return cand
            raise LibraryNotFound(f"{env_var}={env}: no {name} in that directory")
        if not p.is_file():
            raise LibraryNotFound(f"{env_var}={env}: no such file")
        return p
    cands = [_PACKAGE / name, _installed(name), _CHECKOUT / "build" / "firmware_c" / sub / name]
    for c in cands:
        if c is not None and c.is_file():
            return c
    raise LibraryNotFound(
        f"{name} not found next to the harness package; install the project "
        f"with 'pip install .' or set {env_var} to a CMake build directory")


def library_path() -> Path:
    """The flight library ``libalvap.so`` (``ALVAP_LIB``)."""
    return shared_library_path(LIBRARY, "ALVAP_LIB")


def batch_library_path() -> Path:
    """The Monte Carlo batch library ``libalvap_batch.so`` (``ALVAP_BATCH_LIB``)."""
    return shared_library_path(BATCH_LIBRARY, "ALVAP_BATCH_LIB", "batch")


def _executable(p: Path | None) -> bool:
    return p is not None and p.is_file() and os.access(p, os.X_OK)


def program_path(name: str = NODE) -> Path:
    """A program of ``firmware_c/node`` (the node, or the codec driver); raises
    :class:`ProgramNotFound` naming what to build or set."""
    env = os.environ.get("ALVAP_NODE")
    if env and name == NODE:
        p = Path(env)
        if not _executable(p):
            raise ProgramNotFound(f"ALVAP_NODE={env}: not an executable file")
        return p
    cands: list[Path | None] = []
    if env:
        cands.append(Path(env).parent / name)
    lib = os.environ.get("ALVAP_LIB")
    if lib:
        lp = Path(lib)
        cands += _build_tree(lp if lp.is_dir() else lp.parent, "node", name)
    cands += [_PACKAGE / name, _installed(name),
              _CHECKOUT / "build" / "firmware_c" / "node" / name]
    for c in cands:
        if _executable(c):
            assert c is not None
            return c
    raise ProgramNotFound(f"{name} not found: build it with CMake (target {name}) "
                          "or set ALVAP_NODE to the node executable")


def node_path() -> Path:
    """The flight-computer node executable."""
    return program_path(NODE)


def codec_driver_path() -> Path:
    """The CAN codec test driver executable."""
    return program_path(CODEC_DRIVER)


def open_library(path: Path, functions: Iterable[str],
                 error: type[Exception] = LibraryNotFound) -> ctypes.CDLL:
    """Load a compiled part and check that it has every function its binding
    calls: a build older than the package is named as such (``error``), not
    an AttributeError on the first call."""
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as exc:
        raise error(f"{path}: cannot load: {exc}") from None
    missing = [f for f in functions if not hasattr(lib, f)]
    if missing:
        raise error(f"{path}: lacks {', '.join(missing)}: a build older than this package; "
                    "rebuild it (cmake --build) or reinstall")
    return lib
