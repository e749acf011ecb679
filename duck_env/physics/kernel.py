"""The compiled substep loop (``duck_env/physics/csrc/duck_kernel.c``), built on first use.

Python calls per simulation per substep bound the NumPy path's speed: the implicit added
mass must enter ``data.M`` between ``mj_step1`` and ``mj_step2``. The C kernel runs that
sequence and the water loads of :func:`duck_env.physics.hydro.hydrodynamic_loads` for N vehicles
and several substeps in one call, on POSIX threads. It is compiled with the system C
compiler against the installed MuJoCo's own headers and library, cached per source,
MuJoCo version and platform, and loaded with ``ctypes``.

Backend choice, environment variable ``DUCK_ENV_BACKEND``:

* ``auto`` (default): the compiled kernel if it builds, else NumPy with a warning;
* ``c``: the compiled kernel, or an error saying why it cannot be built;
* ``numpy``: the pure-Python reference path (no compiler needed).

``DUCK_ENV_CACHE`` overrides the cache folder (default ``$XDG_CACHE_HOME/duck_env`` or
``~/.cache/duck_env``; a kernel is built or loaded only in a folder no one else can swap
it in (this user's, or sticky like /tmp): a build compiles in a private temporary folder and
moves the file in atomically; a kernel is loaded only if it is this user's, writable by no
one else, and matches the SHA-256 digest its build wrote; a mismatch rebuilds it, a foreign
or shared file is refused), ``CC`` the compiler
(default: Python's own if installed, else ``cc``) and ``DUCK_ENV_CFLAGS`` its optimization
flags
(default ``-O3``; e.g. ``-O3 -march=native`` for a kernel tuned to this CPU).

MuJoCo's profiling timers (``MjData.timer``) cost about a tenth of a substep in clock
reads, so the kernel pauses them, process-wide, while it steps (the physics never reads
them); ``DUCK_ENV_MUJOCO_TIMERS=1`` keeps them running.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import platform
import shlex
import shutil
import stat
import subprocess
import sys
import sysconfig
import tempfile
import warnings
from pathlib import Path

import mujoco

from duck_env.physics import abi
from duck_env.physics.abi import KernelUnavailable

SOURCE = Path(__file__).with_name("csrc") / "duck_kernel.c"
BACKENDS = ("auto", "c", "numpy")

class KernelFallbackWarning(UserWarning):
    """``auto`` fell back to the NumPy path because the kernel cannot be built."""


def backend_setting() -> str:
    """The requested backend, from ``DUCK_ENV_BACKEND`` (default ``auto``)."""
    value = os.environ.get("DUCK_ENV_BACKEND", "auto").strip().lower() or "auto"
    if value not in BACKENDS:
        raise ValueError(f"DUCK_ENV_BACKEND must be one of {BACKENDS}, got {value!r}")
    return value


def resolve_backend(backend: str | None = None) -> str:
    """``"c"`` or ``"numpy"``: the backend a simulation built now will use.

    ``backend`` overrides the environment variable; ``auto`` falls back to NumPy with a
    warning when the kernel cannot be built.
    """
    backend = backend_setting() if backend is None else backend
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "numpy":
        return "numpy"
    try:
        load_library()
    except KernelUnavailable as error:
        if backend == "c":
            raise
        _warn_fallback(_first_failure or str(error))
        return "numpy"
    return "c"


@functools.cache  # once per process: every later simulation falls back the same way
def _warn_fallback(reason: str) -> None:
    warnings.warn(f"duck_env: compiled kernel unavailable, using the NumPy path (about 6x "
                  f"slower; set DUCK_ENV_BACKEND=numpy to silence this): {reason}",
                  KernelFallbackWarning, stacklevel=3)


def _mujoco_library() -> Path:
    folder = Path(mujoco.__file__).parent
    candidates = sorted(folder.glob("libmujoco.so*")) + sorted(folder.glob("libmujoco*.dylib"))
    if not candidates:
        raise KernelUnavailable(f"no libmujoco shared library in {folder}")
    return candidates[0]


def cache_dir() -> Path:
    """Folder of the compiled kernels."""
    if os.environ.get("DUCK_ENV_CACHE", "").strip():  # empty: unset, not the current folder
        return Path(os.environ["DUCK_ENV_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "duck_env"


def _compiler() -> list[str]:
    """``$CC``, else the compiler Python was built with if it is installed, else ``cc``."""
    if os.environ.get("CC"):
        return shlex.split(os.environ["CC"])
    configured = shlex.split(sysconfig.get_config_var("CC") or "")
    if configured and shutil.which(configured[0]):
        return configured
    return ["cc"]


def _optimization_flags() -> list[str]:
    return shlex.split(os.environ.get("DUCK_ENV_CFLAGS", "-O3"))


# -ffp-contract=off: no fused multiply-adds (GCC fuses by default where the CPU has them,
# e.g. aarch64 or -march=native), so the kernel rounds exactly as the NumPy reference
_FIXED_FLAGS = ("-std=gnu11", "-ffp-contract=off", "-fPIC", "-shared")


def _build_command(source: Path, output: Path, library: Path) -> list[str]:
    include = library.parent / "include"
    return [
        *_compiler(), *_optimization_flags(), *_FIXED_FLAGS, f"-I{include}", str(source),
        "-o", str(output), str(library), f"-Wl,-rpath,{library.parent}", "-lpthread", "-lm",
    ]


def _build_key(library: Path) -> str:
    """Hash of what the built file depends on: source, MuJoCo, platform, the compiler as
    configured (``$CC`` or Python's; not resolved, so a cached kernel loads even where no
    compiler is installed) and the flags (and the CPU model when tuning for it)."""
    key = hashlib.sha256(SOURCE.read_bytes())
    key.update(f"{mujoco.__version__}|{platform.machine()}|{sys.platform}|".encode())
    configured = os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc"
    flags = shlex.join([*_optimization_flags(), *_FIXED_FLAGS])
    key.update(f"{configured}|{flags}|{library.parent}|{library.name}".encode())
    if any("native" in flag for flag in _optimization_flags()):
        key.update(_cpu_model().encode())
    return key.hexdigest()[:16]


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(("model name", "flags")):
                return line
    except OSError:
        pass
    return platform.processor()


def _build(target: Path) -> None:
    """Compile the kernel into ``target`` (atomically: concurrent builders do not clash)."""
    if sys.platform == "win32":
        raise KernelUnavailable("building the kernel is not supported on Windows")
    library = _mujoco_library()
    include = library.parent / "include"
    if not (include / "mujoco" / "mujoco.h").exists():
        raise KernelUnavailable(f"MuJoCo headers not found in {include}")
    # the folder was made and found trusted by _load_library; the scratch folder
    # (mkdtemp: mode 0o700) is this user's alone until the finished file moves in
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        scratch = Path(tmp) / target.name
        command = _build_command(SOURCE, scratch, library)
        try:
            result = subprocess.run(command, capture_output=True, text=True, timeout=120)
        except (OSError, subprocess.TimeoutExpired) as error:
            raise KernelUnavailable(f"C compiler {command[0]!r} failed to run: {error}") from None
        if result.returncode != 0:
            raise KernelUnavailable(
                f"{shlex.join(command)} failed:\n{result.stderr.strip()[-2000:]}")
        if not scratch.exists():
            raise KernelUnavailable(f"{shlex.join(command)} exited 0 but wrote no library")
        scratch.chmod(scratch.stat().st_mode & ~(stat.S_IWGRP | stat.S_IWOTH))  # any umask
        digest = Path(tmp) / "digest"
        digest.write_text(_sha256(scratch))
        # library first, its digest last: a build cut in between leaves no valid digest,
        # and the next load rebuilds
        os.replace(scratch, target)
        os.replace(digest, _digest_path(target))


def _digest_path(target: Path) -> Path:
    return target.with_name(target.name + ".sha256")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _untrusted_folder(folder: Path) -> str | None:
    """Why a kernel must not be built in or loaded from ``folder``, or None: no one else
    may be able to swap a file in it (it is this user's and not writable by everyone,
    or it is sticky like /tmp)."""
    if not hasattr(os, "geteuid"):
        return None  # no POSIX ownership (the kernel does not build there anyway)
    uid = os.geteuid()
    info = folder.stat()
    if info.st_uid != uid and not info.st_mode & stat.S_ISVTX:
        return (f"the kernel cache {folder} belongs to another user (uid "
                f"{info.st_uid}); set DUCK_ENV_CACHE to a folder of your own")
    if info.st_mode & stat.S_IWOTH and not info.st_mode & stat.S_ISVTX:
        return (f"the kernel cache {folder} is writable by everyone; make it private "
                f"(chmod o-w) or set DUCK_ENV_CACHE to a folder of your own")
    return None


def _untrusted(target: Path) -> str | None:
    """Why the cached ``target`` must not be loaded, or None. Loading a shared library runs
    its code: it must be this user's and writable by no one else, in a folder where
    no one else can swap it (:func:`_untrusted_folder`)."""
    problem = _untrusted_folder(target.parent)
    if problem is not None or not hasattr(os, "geteuid"):
        return problem
    uid = os.geteuid()
    own = target.stat()
    if own.st_uid != uid:
        return (f"{target} belongs to another user (uid {own.st_uid}); a shared library runs "
                f"code when loaded, so it is not loaded; delete it or set DUCK_ENV_CACHE")
    if own.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return f"{target} is writable by others, so it is not loaded; delete it"
    return None


def _intact(target: Path) -> bool:
    """The cached library is byte for byte what this user's build wrote (its digest)."""
    digest = _digest_path(target)
    try:
        return digest.read_text().strip() == _sha256(target)
    except OSError:
        return False


_first_failure: str | None = None  # why the last build failed, so it is not retried


def load_library() -> ctypes.CDLL:
    """Build (once per source, MuJoCo version and flags) and load the kernel; a failure is
    remembered too, so a process tries to build at most once (``cache_clear()`` forgets).

    Raises:
        KernelUnavailable: no working C compiler, headers, or a version mismatch.
    """
    global _first_failure
    if _first_failure is not None:
        raise KernelUnavailable(_first_failure)
    try:
        return _load_library()
    except KernelUnavailable as error:
        _first_failure = str(error)
        raise
    except OSError as error:  # e.g. an unwritable cache folder
        _first_failure = f"cannot build the kernel in {cache_dir()}: {error}"
        raise KernelUnavailable(_first_failure) from None


def _cache_clear() -> None:
    global _first_failure
    _first_failure = None
    _load_library.cache_clear()


load_library.cache_clear = _cache_clear


@functools.cache
def _load_library() -> ctypes.CDLL:
    suffix = ".dylib" if sys.platform == "darwin" else ".so"
    target = cache_dir() / f"duck_kernel-{_build_key(_mujoco_library())}{suffix}"
    # one trust rule for a cached load and a fresh build: never in or from a folder that
    # another user can write without the sticky bit (a file built there could be swapped
    # between its move-in and its load)
    target.parent.mkdir(mode=0o700, parents=True, exist_ok=True)  # private if new
    problem = _untrusted_folder(target.parent)
    if problem is not None:
        raise KernelUnavailable(problem)
    if target.exists():
        problem = _untrusted(target)
        if problem is not None:
            raise KernelUnavailable(problem)
        if not _intact(target):  # corrupt, truncated, replaced, or from an older duck_env
            warnings.warn(f"duck_env: the cached kernel {target} has no valid digest of its "
                          f"build (corrupt, replaced, or from an older duck_env); rebuilding it",
                          stacklevel=3)
            _build(target)
    else:
        _build(target)
    problem = _untrusted(target)  # what was just moved in is checked as a cached file is
    if problem is not None:
        raise KernelUnavailable(problem)
    try:
        lib = ctypes.CDLL(str(target))
    except OSError as error:
        raise KernelUnavailable(f"cannot load {target}: {error}") from None
    if lib.duck_mujoco_version() != mujoco.mj_version():
        raise KernelUnavailable(
            f"kernel built for MuJoCo {lib.duck_mujoco_version()}, running "
            f"{mujoco.mj_version()}; delete {target}")
    abi.check(lib)
    abi.declare(lib)
    lib.duck_keep_mujoco_timers(int(keep_mujoco_timers()))
    return lib


def keep_mujoco_timers() -> bool:
    """``DUCK_ENV_MUJOCO_TIMERS`` set (to anything but ``0``): MuJoCo's timers keep running
    during the kernel's substeps."""
    return os.environ.get("DUCK_ENV_MUJOCO_TIMERS", "0") not in ("", "0")
