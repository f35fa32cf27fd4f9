"""improper_style neohookean: build, loading, energy/forces/virial, errors, published-script use."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fem_vs_lattice.physics.references import first_piola_stress, neo_hookean_energy_density
from lattice import plugin_build
from lattice.lammps_library import new_lammps

DATA = Path(__file__).parent / "data"
LMP_EXE = Path(sys.executable).parent / "lmp"

LMP_STYLE_GLOBAL, LMP_STYLE_ATOM = 0, 1
LMP_TYPE_SCALAR, LMP_TYPE_VECTOR, LMP_TYPE_ARRAY = 0, 1, 2


# ----------------------------------------------------------------------------------------------
# helpers

def block_data(nx, ny, G, lam, *, periodic, springs=True, A0=1.0):
    """Data file text (atom_style molecular) of an nx x ny square-element block, spacing 1.

    Atom (i, j) sits at (i, j); impropers in the published order (bottom-left, top-right,
    top-left, bottom-right). Springs per PHYSICS.md: diagonal K = G/6, edge shared by two
    elements K = G/6, outer edge K = G/12, all r0 = 0. periodic: box periodic in x and y
    (nx, ny >= 3 so that no two bonds join the same pair of atoms).
    """
    na_x, na_y = (nx, ny) if periodic else (nx + 1, ny + 1)

    def aid(i, j):
        return 1 + (i % na_x) + na_x * (j % na_y)

    atoms = [(aid(i, j), float(i), float(j)) for j in range(na_y) for i in range(na_x)]
    bonds = []
    if springs:
        for j in range(na_y):
            for i in range(nx):
                outer = not periodic and j in (0, ny)
                bonds.append((3 if outer else 2, aid(i, j), aid(i + 1, j)))
        for i in range(na_x):
            for j in range(ny):
                outer = not periodic and i in (0, nx)
                bonds.append((3 if outer else 2, aid(i, j), aid(i, j + 1)))
        for j in range(ny):
            for i in range(nx):
                bonds.append((1, aid(i, j), aid(i + 1, j + 1)))
                bonds.append((1, aid(i, j + 1), aid(i + 1, j)))
    imps = [(aid(i, j), aid(i + 1, j + 1), aid(i, j + 1), aid(i + 1, j))
            for j in range(ny) for i in range(nx)]
    if periodic:
        xlo, xhi, ylo, yhi = -0.5, nx - 0.5, -0.5, ny - 0.5
    else:
        xlo, xhi, ylo, yhi = -1.0, nx + 1.0, -1.0, ny + 1.0
    out = ["block for test_plugin.py", "",
           f"{len(atoms)} atoms", f"{len(bonds)} bonds", f"{len(imps)} impropers", "",
           "1 atom types", f"{3 if springs else 0} bond types", "1 improper types", "",
           f"{xlo} {xhi} xlo xhi", f"{ylo} {yhi} ylo yhi", "-0.5 0.5 zlo zhi",
           "0.0 0.0 0.0 xy xz yz", "",
           "Masses", "", "1 1.0", ""]
    if springs:
        out += ["Bond Coeffs # harmonic", "",
                f"1 {G / 6!r} 0.0", f"2 {G / 6!r} 0.0", f"3 {G / 12!r} 0.0", ""]
    out += ["Improper Coeffs # neohookean", "", f"1 {G!r} {lam!r} {A0!r}", "",
           "Atoms # molecular", ""]
    out += [f"{a} 1 1 {x!r} {y!r} 0.0" for a, x, y in atoms]
    if bonds:
        out += ["", "Bonds", ""] + [f"{n} {t} {a} {b}" for n, (t, a, b) in enumerate(bonds, 1)]
    out += ["", "Impropers", ""] + [f"{n} 1 {a} {b} {c} {d}"
                                     for n, (a, b, c, d) in enumerate(imps, 1)]
    return "\n".join(out) + "\n"


def setup_block(tmp_path, nx, ny, G, lam, *, periodic, springs=True, newton_bond="on"):
    path = tmp_path / f"block_{nx}x{ny}_{periodic}_{springs}.data"
    path.write_text(block_data(nx, ny, G, lam, periodic=periodic, springs=springs))
    lmp = new_lammps()
    lmp.commands_string(f"""
        units metal
        dimension 2
        boundary {'p p p' if periodic else 'f f p'}
        atom_style molecular
        newton on {newton_bond}
        comm_modify cutoff 3.0
        {'bond_style harmonic' if springs else ''}
        improper_style neohookean
        read_data {path}
        compute eimp all pe improper
        compute epot all pe
        compute peatom all pe/atom
        compute p all pressure NULL virial
        compute satom all stress/atom NULL virial
        thermo_style custom step pe c_eimp c_p[1] c_p[2] c_p[4]
    """)
    return lmp


def gather_x(lmp):
    return np.array(lmp.gather_atoms("x", 1, 3), dtype=float).reshape(-1, 3)


def scatter_x(lmp, x):
    lmp.scatter_atoms("x", 1, 3, np.ctypeslib.as_ctypes(np.ascontiguousarray(x, float).ravel()))


def improper_energy(lmp):
    lmp.command("run 0")
    return lmp.extract_compute("eimp", LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR)


def element_areas(x, nx, ny):
    """Signed areas of the non-periodic block's elements, published formula."""
    def aid(i, j):
        return i + (nx + 1) * j
    A = []
    for j in range(ny):
        for i in range(nx):
            d = x[aid(i, j), :2] - x[aid(i + 1, j + 1), :2]
            e = x[aid(i + 1, j), :2] - x[aid(i, j + 1), :2]
            A.append(0.5 * (d[0] * e[1] - d[1] * e[0]))
    return np.array(A)


# ----------------------------------------------------------------------------------------------
# build and loading

def test_version_string_is_derived_from_the_wheel():
    assert plugin_build.lammps_version_string("2025.7.22.4.0") == "22 Jul 2025"
    assert plugin_build.lammps_version_string("2024.8.29.1") == "29 Aug 2024"
    assert plugin_build.lammps_version_string("2023.2.2") == "2 Feb 2023"
    assert plugin_build.lammps_version_string() == "22 Jul 2025"
    with pytest.raises(plugin_build.PluginBuildError):
        plugin_build.lammps_version_string("not.a.version")


def test_cached_plugin_directory_holds_only_the_plugin():
    d = Path(plugin_build.plugin_directory())
    assert [p.name for p in d.iterdir()] == ["neohookeanplugin.so"]
    assert d.parent.name == "plugin"
    assert d.name.startswith("lammps-2025.7.22")
    assert plugin_build.plugin_directory() == str(d)  # cached: same answer


def test_fresh_cache_builds_concurrently_without_importing_lammps(tmp_path):
    """Two processes race for an empty cache; both get the same directory, one .so, no lammps."""
    code = ("import sys; from lattice.plugin_build import plugin_directory; "
            "d = plugin_directory(); assert 'lammps' not in sys.modules, 'imported lammps'; "
            "print(d)")
    env = dict(os.environ, FEM_VS_LATTICE_CACHE=str(tmp_path / "cache"))
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    for p, (out, err) in zip(procs, outs):
        assert p.returncode == 0, err
    dirs = {out.strip() for out, _ in outs}
    assert len(dirs) == 1
    d = Path(dirs.pop())
    assert d.is_relative_to(tmp_path / "cache" / "plugin")
    assert [p.name for p in d.iterdir()] == ["neohookeanplugin.so"]
    # exactly one of the two compiled, the other waited on the lock and found the result
    assert sum("compiled" in err for _, err in outs) == 1
    # nothing but the key directory, its lock and its build log next to it
    assert sorted(p.name for p in d.parent.iterdir()) == sorted(
        [d.name, d.name + ".lock", d.name + ".build.log"])


def test_compile_failure_reports_compiler_output(tmp_path, monkeypatch):
    bad = tmp_path / "src"
    bad.mkdir()
    for name in plugin_build.SOURCES + plugin_build.HEADERS:
        (bad / name).write_text((plugin_build.SOURCE_DIR / name).read_text())
    (bad / "improper_neohookean.cpp").write_text("this is not C++;\n")
    monkeypatch.setattr(plugin_build, "SOURCE_DIR", bad)
    monkeypatch.setenv("FEM_VS_LATTICE_CACHE", str(tmp_path / "cache"))
    with pytest.raises(plugin_build.PluginBuildError, match="this is not C"):
        plugin_build.plugin_directory()
    # no half-written plugin left behind
    assert not list((tmp_path / "cache").rglob("*plugin.so"))


def test_new_lammps_has_the_style():
    lmp = new_lammps()
    try:
        assert lmp.has_style("improper", "neohookean")
        lmp2 = new_lammps()  # a second instance in the same process also gets it
        assert lmp2.has_style("improper", "neohookean")
        lmp2.close()
    finally:
        lmp.close()


def test_new_lammps_loads_the_plugin_itself_if_auto_load_did_not(tmp_path):
    code = ("import os, lammps; os.environ['LAMMPS_PLUGIN_PATH'] = ''; "
            "from lattice.lammps_library import new_lammps; "
            "lmp = new_lammps(['-log', 'log.lammps', '-screen', 'none', '-nocite']); "
            "print(lmp.has_style('improper', 'neohookean'))")
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, text=True,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "True"
    log = (tmp_path / "log.lammps").read_text()
    assert "Loaded 1 plugins" not in log  # nothing auto-loaded ...
    assert "Loading plugin: neo-Hookean lattice area term" in log  # ... explicit load instead


# ----------------------------------------------------------------------------------------------
# energy and forces

@pytest.mark.parametrize("G,lam", [(2.0, 40.0), (200.0, 4000.0), (1.0, 0.0), (3.0, 7.5)])
def test_forces_are_minus_energy_gradient(tmp_path, G, lam):
    nx, ny = 3, 2
    lmp = setup_block(tmp_path, nx, ny, G, lam, periodic=False, springs=False)
    try:
        rng = np.random.default_rng(int(G * 10 + lam))
        x = gather_x(lmp)
        x[:, :2] += rng.uniform(-0.2, 0.2, size=(len(x), 2))  # non-affine, J > 0 everywhere
        A = element_areas(x, nx, ny)
        assert A.min() > 0.3
        scatter_x(lmp, x)
        E = improper_energy(lmp)

        # energy against the closed form, element by element
        J = A / 1.0
        E_expected = np.sum(0.5 * lam * np.log(J) ** 2 - G * np.log(J) - G)
        assert E == pytest.approx(E_expected, rel=1e-13, abs=1e-12 * G)

        # per-atom energies (compute pe/atom) sum to the total
        lmp.command("run 0")
        eatom = np.array([lmp.extract_compute("peatom", LMP_STYLE_ATOM, LMP_TYPE_VECTOR)[i]
                          for i in range(len(x))])
        assert eatom.sum() == pytest.approx(E, rel=1e-13, abs=1e-12 * G)

        f = np.array(lmp.gather_atoms("f", 1, 3), dtype=float).reshape(-1, 3)
        assert np.all(f[:, 2] == 0.0)
        h = 1e-5
        fd = np.zeros((len(x), 2))
        for a in range(len(x)):
            for k in range(2):
                xp = x.copy(); xp[a, k] += h
                xm = x.copy(); xm[a, k] -= h
                scatter_x(lmp, xp); ep = improper_energy(lmp)
                scatter_x(lmp, xm); em = improper_energy(lmp)
                fd[a, k] = -(ep - em) / (2 * h)
        scale = np.abs(f[:, :2]).max()
        assert scale > 0.1 * G
        np.testing.assert_allclose(f[:, :2], fd, rtol=0, atol=1e-7 * scale)
    finally:
        lmp.close()


def test_reference_state_is_stress_and_energy_free(tmp_path):
    lmp = setup_block(tmp_path, 3, 3, 2.0, 40.0, periodic=True)
    try:
        lmp.command("run 0")
        assert abs(lmp.extract_compute("epot", LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR)) < 1e-12
        # springs alone hold +G A0 per element, the area term -G A0
        assert lmp.extract_compute("eimp", LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR) == pytest.approx(
            -2.0 * 9)
        p = np.array([lmp.extract_compute("p", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)[i]
                      for i in range(6)])
        nktv2p = lmp.extract_global("nktv2p")
        assert np.abs(p).max() / nktv2p < 1e-13  # springs alone would give -G
        f = np.array(lmp.gather_atoms("f", 1, 3), dtype=float)
        assert np.abs(f).max() < 1e-12
    finally:
        lmp.close()


# ----------------------------------------------------------------------------------------------
# virial / stress

@pytest.mark.parametrize("newton_bond", ["on", "off"])
@pytest.mark.parametrize("springs", [True, False])
@pytest.mark.parametrize("F", [
    [[1.1, 0.2], [0.0, 0.95]],
    [[0.9, -0.15], [0.0, 1.2]],
])
def test_virial_equals_cauchy_stress(tmp_path, F, springs, newton_bond):
    """Homogeneous deformation of a periodic block: LAMMPS' virial pressure = -sigma."""
    G, lam = 2.0, 40.0
    nx, ny = 4, 3
    F = np.array(F)
    lmp = setup_block(tmp_path, nx, ny, G, lam, periodic=True, springs=springs,
                      newton_bond=newton_bond)
    try:
        # triclinic box with upper-triangular F: lx *= F00, ly *= F11, xy = F01 * ly0
        lmp.command(f"change_box all x scale {float(F[0, 0])!r} y scale {float(F[1, 1])!r} "
                    f"xy final {float(F[0, 1] * ny)!r} remap units box")
        lmp.command("run 0")
        boxlo, boxhi, xy, yz, xz, _, _ = lmp.extract_box()
        area = (boxhi[0] - boxlo[0]) * (boxhi[1] - boxlo[1])
        assert area == pytest.approx(np.linalg.det(F) * nx * ny, rel=1e-12)

        nktv2p = lmp.extract_global("nktv2p")
        p = np.array([lmp.extract_compute("p", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)[i]
                      for i in range(6)]) / nktv2p
        sigma_lmp = -np.array([[p[0], p[3]], [p[3], p[1]]])

        J = np.linalg.det(F)
        if springs:
            P = first_piola_stress(F, G, lam)
            energy = neo_hookean_energy_density(F, G, lam) * nx * ny
            assert lmp.extract_compute("epot", LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR) == \
                pytest.approx(energy, rel=1e-12)
        else:
            P = (lam * np.log(J) - G) * np.linalg.inv(F).T
        sigma = P @ F.T / J
        np.testing.assert_allclose(sigma_lmp, sigma, rtol=0, atol=1e-12 * (G + lam))
        assert abs(p[2]) < 1e-12 * (G + lam)  # nothing out of plane

        # per-atom stress sums to -(pressure tensor) * area (pxx, pyy, pxy)
        n = nx * ny
        s = lmp.numpy.extract_compute("satom", LMP_STYLE_ATOM, LMP_TYPE_ARRAY)[:n]
        np.testing.assert_allclose(s[:, [0, 1, 3]].sum(axis=0) / nktv2p,
                                   -p[[0, 1, 3]] * area, rtol=0, atol=1e-11 * (G + lam))
    finally:
        lmp.close()


# ----------------------------------------------------------------------------------------------
# errors

def test_inverted_element_raises_with_atom_ids(tmp_path):
    lmp = setup_block(tmp_path, 2, 2, 2.0, 40.0, periodic=False)
    try:
        x = gather_x(lmp)
        x[4, :2] = (-0.2, -0.2)  # atom 5 (top-right of element 1) pushed past bottom-left
        scatter_x(lmp, x)
        with pytest.raises(Exception) as excinfo:
            lmp.command("run 0")
        msg = str(excinfo.value)
        assert "element with atoms 1 5 4 2" in msg
        assert "non-positive area -0.2 " in msg
        assert "nan" not in msg.lower()
        assert type(excinfo.value) is Exception  # serial run: not MPIAbortException
        # the instance stays usable in a serial run
        x[4, :2] = (1.0, 1.0)
        scatter_x(lmp, x)
        lmp.command("run 0")
        assert abs(lmp.get_thermo("pe")) < 1e-12
    finally:
        lmp.close()


def test_degenerate_element_raises(tmp_path):
    lmp = setup_block(tmp_path, 2, 2, 2.0, 40.0, periodic=False, springs=False)
    try:
        x = gather_x(lmp)
        x[4, :2] = (0.0, 0.0)  # atom 5 on top of atom 1: element 1 has zero area
        x[0, :2] = (0.0, 0.0)
        scatter_x(lmp, x)
        with pytest.raises(Exception, match=r"atoms 1 5 4 2 has non-positive area 0 "):
            lmp.command("run 0")
    finally:
        lmp.close()


@pytest.mark.parametrize("coeffs,match", [
    ("1 0.0 40.0 1.0", r"G = 0.0.*need shear modulus G > 0"),
    ("1 -2.0 40.0 1.0", r"G = -2.0.*need shear modulus G > 0"),
    ("1 2.0 -1.0 1.0", r"lam = -1.0.*lam >= 0"),
    ("1 2.0 40.0 0.0", r"A0 = 0.0.*A0 > 0"),
    ("1 2.0 40.0", r"improper_coeff TYPE G lam A0.*got 3"),
    ("1 2.0 forty 1.0", r"forty"),
])
def test_bad_coefficients_are_refused(tmp_path, coeffs, match):
    lmp = setup_block(tmp_path, 2, 2, 2.0, 40.0, periodic=False)
    try:
        with pytest.raises(Exception, match=match):
            lmp.command(f"improper_coeff {coeffs}")
    finally:
        lmp.close()


def test_coefficients_round_trip_through_data_file(tmp_path):
    lmp = setup_block(tmp_path, 2, 2, 2.0, 40.0, periodic=False)
    try:
        lmp.command("improper_coeff 1 200.0 4000.0 1.0")
        lmp.command(f"write_data {tmp_path / 'out.data'}")
    finally:
        lmp.close()
    text = (tmp_path / "out.data").read_text()
    section = text.split("Improper Coeffs")[1].splitlines()
    assert section[0].strip() == "# neohookean"
    assert section[2].split() == ["1", "200", "4000", "1"]


# ----------------------------------------------------------------------------------------------
# the wheel's lmp executable with a script of the published kind (no `plugin load`)

PUBLISHED_SCRIPT = """\
units metal
dimension 2
boundary f f p
atom_style molecular
bond_style harmonic
improper_style neohookean
read_data {data}
improper_coeff 1 2.0 40.0 1.0
thermo_style custom step pe ebond eimp
run 0
print "E_REF $(pe:%.15g)"
change_box all triclinic
change_box all x scale 1.1 y scale 0.95 xy final 0.3 remap units box
run 0
print "E_DEF $(pe:%.15g) LX $(lx:%.15g) LY $(ly:%.15g) XY $(xy:%.15g)"
"""


def run_lmp(tmp_path, script):
    inp = tmp_path / "in.lmp"
    inp.write_text(script)
    env = {k: v for k, v in os.environ.items() if k not in ("LAMMPS_PLUGIN_PATH", "LD_LIBRARY_PATH")}
    proc = subprocess.run([str(LMP_EXE), "-in", str(inp), "-log", "none", "-nocite"],
                          cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout
    return proc.stdout


def printed(out, tag):
    line = next(l for l in out.splitlines() if l.startswith(tag + " "))
    words = line.split()
    return {words[k]: float(words[k + 1]) for k in range(0, len(words), 2)}


def test_lmp_executable_runs_published_script(tmp_path):
    out = run_lmp(tmp_path, PUBLISHED_SCRIPT.format(data=DATA / "published_2x2.data"))
    assert "Loaded 1 plugins from" in out
    assert abs(printed(out, "E_REF")["E_REF"]) < 1e-12
    d = printed(out, "E_DEF")
    F = np.array([[d["LX"] / 3.0, d["XY"] / 3.0], [0.0, d["LY"] / 3.0]])
    np.testing.assert_allclose(F, [[1.1, 0.1], [0.0, 0.95]], rtol=1e-14)
    expected = neo_hookean_energy_density(F, 2.0, 40.0) * 4.0  # 4 elements of area 1
    assert d["E_DEF"] == pytest.approx(expected, rel=1e-12)


def test_plugin_reports_the_library_version(tmp_path):
    """An explicit load prints a notice if the plugin's version string differs from LAMMPS'."""
    so = os.path.join(plugin_build.plugin_directory(), plugin_build.PLUGIN_FILENAME)
    out = run_lmp(tmp_path, f"plugin unload improper neohookean\nplugin load {so}\nplugin list\n")
    assert "Loading plugin: neo-Hookean lattice area term" in out
    assert "compiled for LAMMPS version" not in out
    assert "improper style plugin neohookean" in out


def test_coefficients_round_trip_through_restart_file(tmp_path):
    lmp = setup_block(tmp_path, 2, 2, 2.0, 40.0, periodic=False)
    try:
        lmp.command("improper_coeff 1 3.0 30.0 1.5")
        lmp.command("change_box all x scale 1.2 remap units box")
        lmp.command("run 0")
        energy = lmp.get_thermo("pe")
        lmp.command(f"write_restart {tmp_path / 'r.restart'}")
    finally:
        lmp.close()
    lmp = new_lammps()
    try:
        lmp.command(f"read_restart {tmp_path / 'r.restart'}")
        lmp.command("run 0")
        assert lmp.extract_global("improper_style") == "neohookean"
        assert lmp.get_thermo("pe") == energy
    finally:
        lmp.close()
