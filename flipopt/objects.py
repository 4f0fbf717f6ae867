"""The built-in objects, by name: the default box and the YCB boxes and cans (issue 13).

Each entry says what the object is (shape, size, mass), how it lies on the table at the start, and
where its figures come from. A box lies with its box-frame z axis up, so ``size`` is (length, width,
height on the table); the grasp (the narrowest horizontal edge that fits the gripper,
:func:`flipopt.grasp.choose_grip_axis`), the spin axis (the grip axis) and the face it stands on (the
one normal to its longest edge) follow from the shape, not from this table.

Sizes and masses of the YCB objects: the published table of the YCB object set (B. Calli et al.,
"Benchmarking in Manipulation Research: The YCB Object and Model Set and Benchmarking Protocols",
IEEE Robotics and Automation Magazine, 2015). Their
friction against the pads and the table is not published; they take the default box's 0.8 (printed
cardboard and tin plate on rubber pads lie at 0.5-1.0).

A cylinder lies on its curved side; the fingers close across its diameter, it spins about that
transverse axis and lands on an end face (its window atan(D/L)).
"""

from __future__ import annotations

from dataclasses import dataclass

from flipopt.box import DEFAULT_FRICTION, Box
from flipopt.errors import UnknownNameError

DEFAULT_OBJECT = "default-box"


@dataclass(frozen=True)
class CatalogueObject:
    """One built-in object.

    Attributes:
        name: its catalogue name (``--object``).
        shape: ``"box"`` or ``"cylinder"``.
        size: a box's (length, width, height on the table) [m], box frame; a cylinder's (diameter,
            length, 0) [m].
        mass: [kg].
        lies: how it lies on the table at the start, in words.
        source: where its figures come from.
        friction: Coulomb coefficient against pads and table [-].
    """

    name: str
    shape: str
    size: tuple[float, float, float]
    mass: float
    lies: str
    source: str
    friction: float = DEFAULT_FRICTION

    def box(self) -> Box:
        """The object as a :class:`flipopt.box.Box` (a cylinder's axis along its box frame's x)."""
        if self.shape == "cylinder":
            return Box.cylinder(self.size[0], self.size[1], self.mass, self.friction)
        return Box(size=self.size, mass=self.mass, friction=self.friction)


_YCB = "YCB object set table (Calli et al., IEEE RAM 2015)"

CATALOGUE: dict[str, CatalogueObject] = {o.name: o for o in (
    CatalogueObject("default-box", "box", (0.20, 0.05, 0.08), 0.2,
                    "on its 200 x 50 mm side, 80 mm tall; the fingers close across 50 mm", "flipopt's own box"),
    CatalogueObject("ycb-cracker-box", "box", (0.210, 0.060, 0.158), 0.411,
                    "on its 60 x 210 mm side, 158 mm tall; the fingers would close across 60 mm", _YCB),
    CatalogueObject("ycb-sugar-box", "box", (0.175, 0.038, 0.089), 0.514,
                    "on its 38 x 175 mm side, 89 mm tall; the fingers close across 38 mm", _YCB),
    CatalogueObject("ycb-pudding-box", "box", (0.110, 0.035, 0.089), 0.187,
                    "on its 35 x 110 mm side, 89 mm tall; the fingers close across 35 mm", _YCB),
    CatalogueObject("ycb-gelatin-box", "box", (0.085, 0.028, 0.073), 0.097,
                    "on its 28 x 85 mm side, 73 mm tall; the fingers close across 28 mm", _YCB),
    CatalogueObject("ycb-potted-meat-can", "box", (0.097, 0.050, 0.082), 0.370,
                    "on its 50 x 97 mm side, 82 mm tall; the fingers close across 50 mm (a box-shaped tin)", _YCB),
    CatalogueObject("ycb-tomato-soup-can", "cylinder", (0.066, 0.101, 0.0), 0.349,
                    "on its curved side; the fingers close across its 66 mm diameter", _YCB),
    CatalogueObject("ycb-master-chef-can", "cylinder", (0.102, 0.139, 0.0), 0.414,
                    "on its curved side; its 102 mm diameter nearly fills the 110 mm stroke", _YCB),
)}
"""Every built-in object by name."""


def catalogue_object(name: str) -> CatalogueObject:
    """The built-in object ``name``; raises UnknownNameError listing the names that exist."""
    if name not in CATALOGUE:
        raise UnknownNameError("object", name, list(CATALOGUE))
    return CATALOGUE[name]


def catalogue_box(name: str) -> Box:
    """The built-in object ``name`` as a :class:`flipopt.box.Box` (:meth:`CatalogueObject.box`)."""
    return catalogue_object(name).box()
