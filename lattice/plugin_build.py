"""Build (once, cached) the `improper_style neohookean` LAMMPS plugin.

`plugin_directory()` is registered as the `lammps.plugins` entry point ``neohookean``
(pyproject.toml). The LAMMPS wheel calls every such entry point when ``lammps`` is imported
(``lammps/__init__.py`` imports ``lammps.executable``) and when its ``lmp`` wrapper starts, and
puts the returned directories on ``LAMMPS_PLUGIN_PATH``; LAMMPS then loads every ``*plugin.so``
in them when an instance is created. So an input script using ``improper_style neohookean``
needs no ``plugin load`` line.

Because it runs *inside* ``import lammps`` this module must not import ``lammps`` (that would
be circular). The wheel is located with importlib.util.find_spec / importlib.metadata instead.

Cache layout (the key changes with the LAMMPS wheel version, its location, the C++ sources and
the compile command, so an upgrade or a source edit triggers a rebuild)::

    <cache>/plugin/<key>/neohookeanplugin.so    # the only file in the directory LAMMPS scans
    <cache>/plugin/<key>.lock                   # fcntl lock serialising concurrent builds
    <cache>/plugin/<key>.build.log              # compiler command and output of the last build

``<cache>`` is ``$FEM_VS_LATTICE_CACHE`` if set, else ``$XDG_CACHE_HOME/fem_vs_lattice``,
else ``~/.cache/fem_vs_lattice``. ``<key>`` looks like ``lammps-2025.7.22.4.0-<16 hex>``.
The compiler is ``$CXX`` if set, else the mpich wheel's ``mpicxx``, else ``c++``.
"""
from __future__ import annotations

import fcntl
import hashlib
import importlib.metadata as metadata
import importlib.util
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PLUGIN_FILENAME = "neohookeanplugin.so"
SOURCE_DIR = Path(__file__).resolve().parent / "plugin"
SOURCES = ("improper_neohookean.cpp", "neohookean_plugin.cpp")
HEADERS = ("improper_neohookean.h",)
CACHE_ENV = "FEM_VS_LATTICE_CACHE"

_MONTHS = ("Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec")


class PluginBuildError(RuntimeError):
    """The plugin could not be compiled; the message carries the command and compiler output."""


def lammps_wheel_version() -> str:
    """Version of the installed ``lammps`` distribution, e.g. ``'2025.7.22.4.0'``."""
    return metadata.version("lammps")


def lammps_version_string(wheel_version: str | None = None) -> str:
    """LAMMPS' own version string (``LAMMPS_VERSION``, ``lmp->version``) for the installed wheel.

    The wheel version is ``YYYY.M.D[.update...]``; LAMMPS names its versions ``"D Mon YYYY"``
    without a leading zero, e.g. ``2025.7.22.4.0 -> "22 Jul 2025"``. A plugin must register
    with exactly this string.
    """
    v = wheel_version if wheel_version is not None else lammps_wheel_version()
    try:
        year, month, day = (int(p) for p in v.split(".")[:3])
        if not (1 <= month <= 12 and 1 <= day <= 31 and year >= 2000):
            raise ValueError
    except ValueError:
        raise PluginBuildError(
            f"cannot derive the LAMMPS version string from lammps wheel version {v!r}: "
            "expected YYYY.M.D[...]"
        ) from None
    return f"{day} {_MONTHS[month - 1]} {year}"


def _lammps_package_dir() -> Path:
    spec = importlib.util.find_spec("lammps")  # locates, does not import
    if spec is None or not spec.submodule_search_locations:
        raise PluginBuildError("the lammps package is not installed in this environment")
    return Path(list(spec.submodule_search_locations)[0]).resolve()


def _mpich_file(name: str) -> Path | None:
    """Path of the first file called `name` in the mpich wheel, or None."""
    try:
        files = metadata.files("mpich") or []
    except metadata.PackageNotFoundError:
        return None
    for f in files:
        if f.name == name:
            p = Path(f.locate()).resolve()
            if p.exists():
                return p
    return None


def libmpi_path() -> Path | None:
    """``libmpi.so.12`` of the mpich wheel (the MPI liblammps.so was linked against)."""
    return _mpich_file("libmpi.so.12")


def cache_root() -> Path:
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "fem_vs_lattice"


def _compiler() -> list[str]:
    if os.environ.get("CXX"):
        return shlex.split(os.environ["CXX"])
    mpicxx = _mpich_file("mpicxx")
    if mpicxx is not None and os.access(mpicxx, os.X_OK):
        return [str(mpicxx)]
    return ["c++"]


def _build_command(output: str) -> list[str]:
    """Compiler invocation writing the plugin to `output`."""
    lmp_dir = _lammps_package_dir()
    include = lmp_dir / "include" / "lammps"
    if not (include / "improper.h").exists():
        raise PluginBuildError(f"LAMMPS headers not found in {include} (is this the lammps wheel?)")
    liblammps = lmp_dir / "liblammps.so"
    if not liblammps.exists():
        liblammps = lmp_dir / "liblammps.so.0"
    if not liblammps.exists():
        raise PluginBuildError(f"liblammps.so not found in {lmp_dir}")

    cmd = _compiler() + [
        "-std=c++17", "-O2", "-fPIC", "-shared",
        "-DLAMMPS_SMALLBIG",
        f'-DNEOHOOKEAN_LAMMPS_VERSION="{lammps_version_string()}"',
    ]
    libmpi = libmpi_path()
    if libmpi is not None:
        # mpi.h of the mpich wheel: <prefix>/include next to <prefix>/lib/libmpi.so.12
        cmd.append(f"-I{libmpi.parent.parent / 'include'}")
    cmd.append(f"-I{include}")
    cmd += [str(SOURCE_DIR / s) for s in SOURCES]
    cmd += ["-o", output, str(liblammps), f"-Wl,-rpath,{lmp_dir}"]
    if libmpi is not None:
        cmd += [str(libmpi), f"-Wl,-rpath,{libmpi.parent}"]
    return cmd


def _cache_key() -> str:
    h = hashlib.sha256()
    for name in SOURCES + HEADERS:
        h.update(name.encode() + b"\0")
        try:
            h.update((SOURCE_DIR / name).read_bytes())
        except OSError as exc:
            raise PluginBuildError(f"plugin source {SOURCE_DIR / name} is missing: {exc}") from None
        h.update(b"\0")
    h.update("\0".join(_build_command("OUT")).encode())
    return f"lammps-{lammps_wheel_version()}-{h.hexdigest()[:16]}"


def _compile(target: Path, log: Path) -> float:
    """Compile into a temporary file next to the cache directory, then rename it into place."""
    fd, tmp = tempfile.mkstemp(prefix=".build-", suffix=".so.tmp", dir=target.parent.parent)
    os.close(fd)
    cmd = _build_command(tmp)
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    except OSError as exc:
        os.unlink(tmp)
        raise PluginBuildError(
            f"cannot run the C++ compiler {cmd[0]!r} to build the neohookean LAMMPS plugin: {exc}. "
            "Install a C++17 compiler or set CXX."
        ) from None
    elapsed = time.perf_counter() - t0
    log.write_text(f"$ {shlex.join(cmd)}\n{proc.stdout}\n"
                   f"exit status {proc.returncode}, {elapsed:.2f} s\n")
    if proc.returncode != 0 or os.path.getsize(tmp) == 0:
        os.unlink(tmp)
        raise PluginBuildError(
            "compiling the neohookean LAMMPS plugin failed "
            f"(exit status {proc.returncode}).\ncommand: {shlex.join(cmd)}\n"
            f"compiler output:\n{proc.stdout}"
        )
    os.chmod(tmp, 0o755)
    target.parent.mkdir(parents=True, exist_ok=True)
    os.replace(tmp, target)
    return elapsed


def plugin_directory() -> str:
    """Directory holding only ``neohookeanplugin.so``, compiled first if not cached.

    Safe to call from several processes at once (an fcntl lock serialises the build; the
    shared object appears atomically). Raises PluginBuildError with the compiler's output
    if compilation fails.
    """
    key = _cache_key()
    plugin_root = cache_root() / "plugin"
    target = plugin_root / key / PLUGIN_FILENAME
    if target.is_file():
        return str(target.parent)

    try:
        plugin_root.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PluginBuildError(
            f"cannot create the plugin cache directory {plugin_root}: {exc}; "
            f"point {CACHE_ENV} to a writable directory"
        ) from None
    with open(plugin_root / f"{key}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if not target.is_file():  # another process may have built it meanwhile
                elapsed = _compile(target, plugin_root / f"{key}.build.log")
                print(f"fem_vs_lattice: compiled {target} in {elapsed:.1f} s", file=sys.stderr)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    return str(target.parent)


def plugin_path() -> str:
    """Full path of the (built) ``neohookeanplugin.so``."""
    return os.path.join(plugin_directory(), PLUGIN_FILENAME)


def clear_cache() -> None:
    """Remove every cached plugin build (all keys)."""
    shutil.rmtree(cache_root() / "plugin", ignore_errors=True)
