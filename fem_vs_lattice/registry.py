"""All scenes by name."""
from .scene_jkr import JKR
from .scene_pulloff import PULLOFF
from .scene_uniaxial import UNIAXIAL
from .scene_wrinkle import WRINKLE
from .scenes import SceneError

SCENES = {s.name: s for s in (UNIAXIAL, WRINKLE, JKR, PULLOFF)}


def get_scene(name):
    try:
        return SCENES[name]
    except KeyError:
        raise SceneError(f"unknown scene {name!r}; allowed: {', '.join(SCENES)}") from None
