"""Beam cross-sections: area, second moments, torsion constant, shear areas.

Local section axes: the beam axis is local ``x``; ``y`` and ``z`` span the
section (local ``y`` set by the element's orientation vector, see
:mod:`cabdyn.fem.elements.beam`).  ``iy = int z^2 dA`` (bending about y, deflection
along z), ``iz = int y^2 dA``; ``shear_area_y`` carries the shear force along y
(with ``iz``), ``shear_area_z`` along z (with ``iy``).  For the shape
constructors ``width`` runs along local y and ``height`` along local z.

A :class:`Section` built directly without shear areas is shear-rigid
(``inf``: the Euler-Bernoulli limit); the constructors set shear areas from
shape factors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from cabdyn.core.errors import ModelError

ArrayLike = float | np.ndarray


@dataclass(frozen=True)
class Section:
    """Cross-section properties (scalars, or arrays ``(n,)`` one per element).

    Attributes
    ----------
    area : float or (n,) float [m^2]
    iy, iz : float or (n,) float [m^4]
        Second moments of area about local y and z.
    j : float or (n,) float [m^4]
        Saint-Venant torsion constant.
    shear_area_y, shear_area_z : float or (n,) float [m^2]
        Effective shear areas ``k A`` for shear along local y and z;
        ``inf`` is shear-rigid (Euler-Bernoulli).
    """

    area: ArrayLike
    iy: ArrayLike
    iz: ArrayLike
    j: ArrayLike
    shear_area_y: ArrayLike = math.inf
    shear_area_z: ArrayLike = math.inf

    @property
    def polar(self) -> ArrayLike:
        """Polar second moment ``iy + iz`` [m^4] (torsional rotary inertia per rho)."""
        return self.iy + self.iz

    def broadcast(self, n: int) -> Section:
        """The same section as ``(n,)`` float arrays."""
        return Section(**{f.name: np.broadcast_to(np.asarray(getattr(self, f.name), float), (n,))
                          for f in fields(self)})

    def euler_bernoulli(self) -> Section:
        """This section made shear-rigid (``shear_area_* = inf``)."""
        return replace(self, shear_area_y=math.inf, shear_area_z=math.inf)


@dataclass(frozen=True)
class Shape:
    """The standard shape a :class:`Section` was made from (for writing a deck that names it).

    Attributes
    ----------
    kind : str
        ``"rectangle"``, ``"box"``, ``"round_tube"``, ``"circle"`` or ``"i"`` (the model
        file's ``section.shape``).
    sizes : tuple of (str, float)
        Its size keys and values [m], as in the model file (``width`` along local y,
        ``height`` along local z).
    """

    kind: str
    sizes: tuple[tuple[str, float], ...]

    def size(self, key: str) -> float:
        """The size ``key`` [m]."""
        return dict(self.sizes)[key]


def stack_sections(sections: list[Section], index: np.ndarray) -> Section:
    """Per-element section arrays: element ``e`` gets ``sections[index[e]]``."""
    index = np.asarray(index, dtype=np.int64)
    return Section(**{f.name: np.array([float(getattr(s, f.name)) for s in sections])[index]
                      for f in fields(Section)})


def _positive(key: str, **values: float) -> None:
    for name, value in values.items():
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
            raise ModelError(f"{key}.{name}: expected a positive finite number, found {value!r}")


def _wall_fits(key: str, name: str, wall: float, limit: float, what: str) -> None:
    if wall >= limit:
        raise ModelError(f"{key}.{name}: expected < {limit:g} ({what}), found {wall:g}")


def check_section(section: Section, key: str = "section") -> None:
    """Raise :class:`ModelError` unless every property is positive (shear areas may be inf)."""
    for f in fields(section):
        value = np.asarray(getattr(section, f.name), dtype=float)
        if np.any(np.isnan(value) | (value <= 0)) or (
            not f.name.startswith("shear") and not np.all(np.isfinite(value))
        ):
            raise ModelError(f"{key}.{f.name}: expected positive finite values, found {value}")


def rectangle(width: float, height: float, *, nu: float = 0.3, key: str = "section") -> Section:
    """Solid rectangle, ``width`` along y, ``height`` along z.

    Torsion constant by Roark's formula (within about 0.2 % of the exact
    series for all aspect ratios), shear coefficient by Cowper
    ``k = 10 (1 + nu) / (12 + 11 nu)``.

    References
    ----------
    Young, W. C. and Budynas, R. G., *Roark's Formulas for Stress and Strain*,
    7th ed., Table 10.7 case 4.  Cowper, G. R., "The shear coefficient in
    Timoshenko's beam theory", J. Appl. Mech. 33 (1966) 335-340.
    """
    _positive(key, width=width, height=height)
    a, b = max(width, height), min(width, height)
    j = a * b**3 * (1 / 3 - 0.21 * (b / a) * (1 - b**4 / (12 * a**4)))
    area = width * height
    k = 10 * (1 + nu) / (12 + 11 * nu)
    return Section(area, width * height**3 / 12, height * width**3 / 12, j, k * area, k * area)


def circle(diameter: float, *, nu: float = 0.3, key: str = "section") -> Section:
    """Solid circle; Cowper's ``k = 6 (1 + nu) / (7 + 6 nu)``; ``j = pi d^4 / 32`` (exact)."""
    _positive(key, diameter=diameter)
    area = math.pi * diameter**2 / 4
    i = math.pi * diameter**4 / 64
    k = 6 * (1 + nu) / (7 + 6 * nu)
    return Section(area, i, i, 2 * i, k * area, k * area)


def round_tube(diameter: float, wall: float, *, nu: float = 0.3, key: str = "section") -> Section:
    """Circular tube of outer ``diameter``; exact area, I and J = 2 I; Cowper's k.

    ``k = 6 (1 + nu)(1 + m^2)^2 / ((7 + 6 nu)(1 + m^2)^2 + (20 + 12 nu) m^2)``,
    ``m = d_inner / d_outer`` (Cowper 1966).
    """
    _positive(key, diameter=diameter, wall=wall)
    _wall_fits(key, "wall", wall, diameter / 2, "half the diameter")
    d_in = diameter - 2 * wall
    area = math.pi * (diameter**2 - d_in**2) / 4
    i = math.pi * (diameter**4 - d_in**4) / 64
    m2 = (d_in / diameter) ** 2
    k = 6 * (1 + nu) * (1 + m2) ** 2 / ((7 + 6 * nu) * (1 + m2) ** 2 + (20 + 12 * nu) * m2)
    return Section(area, i, i, 2 * i, k * area, k * area)


def box(width: float, height: float, wall: float, *, key: str = "section") -> Section:
    """Rectangular hollow section of uniform ``wall``: exact area and I, Bredt J.

    Bredt's thin-walled torsion constant on the wall mid-line,
    ``J = 4 A_m^2 t / s = 2 t (b - t)^2 (h - t)^2 / (b + h - 2 t)``; shear
    areas are those of the walls parallel to the shear force
    (``2 t h`` along z, ``2 t b`` along y).

    References
    ----------
    Young and Budynas, *Roark's Formulas*, 7th ed., Table 10.7 case 16.
    """
    _positive(key, width=width, height=height, wall=wall)
    _wall_fits(key, "wall", wall, min(width, height) / 2, "half the smaller outer dimension")
    bi, hi = width - 2 * wall, height - 2 * wall
    area = width * height - bi * hi
    iy = (width * height**3 - bi * hi**3) / 12
    iz = (height * width**3 - hi * bi**3) / 12
    bm, hm = width - wall, height - wall
    j = 2 * wall * bm**2 * hm**2 / (bm + hm)
    return Section(area, iy, iz, j, 2 * wall * width, 2 * wall * height)


def i_beam(
    height: float, width: float, web: float, flange: float, *, key: str = "section"
) -> Section:
    """Doubly symmetric I section: ``height`` along z, flanges ``width`` along y.

    ``web`` and ``flange`` are the thicknesses.  Exact area and I (fillets
    ignored); open thin-walled torsion ``J = (2 b t_f^3 + (h - t_f) t_w^3) / 3``;
    shear areas ``h t_w`` along z and ``5/6 * 2 b t_f`` along y.

    References
    ----------
    Young and Budynas, *Roark's Formulas*, 7th ed., Table 10.7 case 26.
    """
    _positive(key, height=height, width=width, web=web, flange=flange)
    _wall_fits(key, "web", web, width, "the flange width")
    _wall_fits(key, "flange", flange, height / 2, "half the height")
    hw = height - 2 * flange
    area = 2 * width * flange + hw * web
    iy = (width * height**3 - (width - web) * hw**3) / 12
    iz = (2 * flange * width**3 + hw * web**3) / 12
    j = (2 * width * flange**3 + (height - flange) * web**3) / 3
    return Section(area, iy, iz, j, 5 / 6 * 2 * width * flange, height * web)
