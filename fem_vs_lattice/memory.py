"""Will a run fit in this machine's memory? Said from its size before any work.

The lattice's memory is ruled by the sparse LU factors of its Hessian (the Newton minimiser
factorises it at every step): fill-in of a 2D grid under nested dissection grows like
N log N, so the bytes per atom grow with the lattice. The estimate is the measured peak of a
lattice session plus one factorisation at two sizes (`python -m fem_vs_lattice.studies.benchmarks.memory`,
``reports/data/memory-benchmark.json``), extended by that N log N law, with a factor 2 for the
Newton step's second factor and work arrays. It guards against runs that cannot finish; it is
not a result.
"""
from __future__ import annotations

import math

#: peak bytes per atom of a lattice session plus one Hessian factorisation at `MEASURED_ATOMS`
#: atoms (benchmarks.memory)
BYTES_PER_ATOM = 7.9e3
MEASURED_ATOMS = 80601
#: the Newton step holds about two factors' worth of memory at once
NEWTON_FACTOR = 2.0


def lattice_bytes(atoms: int) -> float:
    """Estimated peak memory of a lattice run of `atoms` atoms (module docstring)."""
    growth = math.log(max(atoms, 2)) / math.log(MEASURED_ATOMS)
    return NEWTON_FACTOR * BYTES_PER_ATOM * atoms * max(growth, 1.0)


def available_bytes() -> float:
    """Memory this process may still use: the cgroup limit if one is set, else MemAvailable."""
    limits = []
    try:
        with open("/sys/fs/cgroup/memory.max") as f:
            text = f.read().strip()
        if text != "max":
            limits.append(float(text))
    except OSError:
        pass
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    limits.append(float(line.split()[1]) * 1024)
    except OSError:
        pass
    return min(limits) if limits else math.inf


def describe(size: dict) -> str:
    """'801,801 atoms, about 14.0 GB' / '120,000 unknowns' for a size estimate."""
    parts = [f"{size[k]:,} {k}" for k in ("atoms", "unknowns") if k in size]
    if "memory_bytes" in size:
        parts.append(f"about {size['memory_bytes'] / 2**30:.1f} GB")
    return ", ".join(parts)


def with_memory(size: dict) -> dict:
    """`size` with the lattice memory estimate added where the atoms are known."""
    return {**size, "memory_bytes": lattice_bytes(size["atoms"])} if "atoms" in size else size


def fits(size: dict) -> bool:
    return size.get("memory_bytes", 0.0) <= available_bytes()
