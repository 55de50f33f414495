"""The result of one angle-of-repose measurement (photo, model pile or profile)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from labkit.repose.fit import LineFit

__all__ = ["ReposeResult"]


@dataclass(frozen=True, eq=False)
class ReposeResult:
    """Angle of repose of one pile, measured on its two flanks.

    Lengths are in ``unit`` ("m" for model piles given in SI, "px" for photos before the
    scale is applied, "mm" after :meth:`scaled`). ``y`` is up; the base is at ``base_y``.

    Attributes
    ----------
    left_deg, right_deg : float
        Inclination of the fitted line on each flank, degrees.
    mean_deg : float
        ``(left_deg + right_deg) / 2``, the value the thesis reports (sec. 5.3).
    left_se_deg, right_se_deg, mean_se_deg : float
        One-sigma fit uncertainties, degrees (``mean_se = sqrt(l^2 + r^2) / 2``).
    left_right_diff_deg : float
        ``|left_deg - right_deg|``; ``diff_flag`` is True when it exceeds the limit the
        measurement used (``inputs['diff_limit_deg']``).
    height : float
        Apex height above the base.
    base_width : float
        Width of the pile's footprint on the base (toe to toe).
    cross_check_deg : float
        ``atan(2 H / D)`` from height and base width (the Miura et al. 1997 reading); a concave
        toe makes it lower than ``mean_deg``.
    fitted_base_width : float
        Distance between the points where the two fitted lines meet the base.
    apex_x, apex_y, base_y, toe_left_x, toe_right_x : float
        Landmarks in the profile's coordinates.
    band : tuple of float
        Height band as fractions of ``height``; ``band_y`` the same as absolute y values.
    left_fit, right_fit : LineFit
        The fitted lines (``y = intercept + slope x``) and the x range they cover.
    profile_x, profile_y : ndarray
        The upper surface profile over the footprint.
    """

    left_deg: float
    right_deg: float
    mean_deg: float
    left_se_deg: float
    right_se_deg: float
    mean_se_deg: float
    left_right_diff_deg: float
    diff_flag: bool
    height: float
    base_width: float
    cross_check_deg: float
    fitted_base_width: float
    apex_x: float
    apex_y: float
    base_y: float
    toe_left_x: float
    toe_right_x: float
    band: tuple
    band_y: tuple
    left_fit: LineFit
    right_fit: LineFit
    profile_x: np.ndarray = field(repr=False)
    profile_y: np.ndarray = field(repr=False)
    unit: str = "m"
    source: str = "profile"
    method: str = ""
    warnings: tuple = ()
    inputs: dict = field(default_factory=dict)

    def scaled(self, factor: float, unit: str) -> ReposeResult:
        """The same result with every length multiplied by ``factor`` (angles unchanged).

        Examples
        --------
        ``res.scaled(1 / px_per_mm, "mm")`` turns a photo's pixel lengths into mm.
        """
        f = float(factor)

        def line(fit: LineFit) -> LineFit:
            return dataclasses.replace(fit, intercept=fit.intercept * f, x0=fit.x0 * f,
                                       x1=fit.x1 * f, resid_scale=fit.resid_scale * f)

        return dataclasses.replace(
            self, height=self.height * f, base_width=self.base_width * f,
            fitted_base_width=self.fitted_base_width * f, apex_x=self.apex_x * f,
            apex_y=self.apex_y * f, base_y=self.base_y * f, toe_left_x=self.toe_left_x * f,
            toe_right_x=self.toe_right_x * f, band_y=tuple(v * f for v in self.band_y),
            left_fit=line(self.left_fit), right_fit=line(self.right_fit),
            profile_x=self.profile_x * f, profile_y=self.profile_y * f, unit=unit)

    def to_dict(self, profile: bool = True) -> dict:
        """Plain dict of the result (arrays as lists; ``profile=False`` leaves them out)."""
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name in ("profile_x", "profile_y"):
                if profile:
                    out[f.name] = np.asarray(v, dtype=float).tolist()
                continue
            if isinstance(v, LineFit):
                v = v.to_dict()
            elif isinstance(v, tuple):
                v = list(v)
            elif isinstance(v, dict):
                v = dict(v)
            out[f.name] = v
        return out
