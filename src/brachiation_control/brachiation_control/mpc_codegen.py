"""A CasADi Function compiled to C once and loaded from an on-disk cache (the MPC's hot path).

CasADi's SX virtual machine runs the shooting linearisation (20 RK4 steps of the Lagrangian
model with their exact Jacobians, about 300 000 instructions) in 6-10 ms; the same Function as
generated C, compiled with ``-O2``, in about 0.3 ms. :func:`compiled` writes the C source
(CasADi's ``CodeGenerator``), compiles it with the system's C compiler (``$CC``, else ``cc``)
into ``<cache>/<name>-<sha256 of the source>.so`` and loads it with ``casadi.external``: a
changed Function (for the MPC: another step ``h``; the model's parameters are an input, not in
the source) is a new file, an equal one is compiled once per machine (about 6 s) and shared by
every process (the benchmark's workers included; files are written to a temporary name and
renamed, so concurrent builders never load half a file).

Without a compiler, or if the build fails, the interpreted Function is returned and
:func:`is_compiled` tells which (results equal to rounding either way).

The cache: ``$BRACHIATION_MPC_CACHE``, else ``$XDG_CACHE_HOME/brachiation/mpc``, else
``~/.cache/brachiation/mpc``.

Core module: CasADi and the standard library; the only I/O is the cache.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

__all__ = ['cache_dir', 'compiled', 'is_compiled']

_COMPILE_TIMEOUT = 300.0   # [s] one compilation


def cache_dir() -> Path:
    """Where the compiled Functions are kept (see the module docstring)."""
    explicit = os.environ.get('BRACHIATION_MPC_CACHE')
    if explicit:
        return Path(explicit)
    base = os.environ.get('XDG_CACHE_HOME') or str(Path.home() / '.cache')
    return Path(base) / 'brachiation' / 'mpc'


def is_compiled(function: ca.Function) -> bool:
    """Whether ``function`` runs compiled code (an external from :func:`compiled`)."""
    return function.class_name() in ('External', 'GenericExternal')


def _source(function: ca.Function) -> str:
    with tempfile.TemporaryDirectory() as work:
        cwd = os.getcwd()
        os.chdir(work)      # CodeGenerator writes into the working directory
        try:
            generator = ca.CodeGenerator(f'{function.name()}.c', {'with_header': False})
            generator.add(function)
            generator.generate()
            return Path(work, f'{function.name()}.c').read_text()
        finally:
            os.chdir(cwd)


def compiled(function: ca.Function) -> ca.Function:
    """``function`` as compiled C from the cache (built there if missing), else itself."""
    compiler = shutil.which(os.environ.get('CC', 'cc'))
    if compiler is None:
        return function
    source = _source(function)
    digest = hashlib.sha256((ca.__version__ + source).encode()).hexdigest()[:16]
    root = cache_dir()
    library = root / f'{function.name()}-{digest}.so'
    if not library.is_file():
        try:
            root.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=root) as work:
                c_file, so_file = Path(work, 'f.c'), Path(work, 'f.so')
                c_file.write_text(source)
                subprocess.run([compiler, '-O2', '-shared', '-fPIC', str(c_file), '-o',
                                str(so_file), '-lm'], check=True, capture_output=True,
                               timeout=_COMPILE_TIMEOUT)
                os.replace(so_file, library)
        except (OSError, subprocess.SubprocessError):
            return function
    try:
        return ca.external(function.name(), str(library))
    except RuntimeError:
        return function
