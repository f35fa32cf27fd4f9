"""All scenes by name."""
from fem_vs_lattice.scenes.jkr import JKR
from fem_vs_lattice.scenes.pulloff import PULLOFF
from fem_vs_lattice.scenes.uniaxial import UNIAXIAL
from fem_vs_lattice.scenes.wrinkle import WRINKLE
from fem_vs_lattice.scenes.base import SceneError

SCENES = {s.name: s for s in (UNIAXIAL, WRINKLE, JKR, PULLOFF)}


def get_scene(name):
    try:
        return SCENES[name]
    except KeyError:
        raise SceneError(f"unknown scene {name!r}; allowed: {', '.join(SCENES)}") from None
