"""Unit handling: one pint registry, conversion of scene values to SI floats.

A scene value is either a plain number (already SI; angles in radians) or a string
``"<number> <unit>"`` such as ``"1200 m/min"``, ``"50 um"``, ``"85 deg"``, ``"12 g/m2"``.
Conversion happens once, at load time; the simulation only ever sees SI floats.
"""

from __future__ import annotations

import decimal
import json
import math
import re

import pint

from crepe_model.errors import SceneError

__all__ = [
    "ANGLE",
    "DIMENSIONLESS",
    "describe_dimension",
    "format_like",
    "format_si",
    "format_value",
    "rounded_up",
    "si_unit",
    "to_si",
    "ureg",
]

ureg = pint.UnitRegistry()
"""The one unit registry of the package (its base units are SI), with the paper industry's
shorthands: gsm (g/m^2), fpm (ft/min) and mpm (m/min) for machine speeds, and the tissue ream
of 3000 ft^2 for basis weights in lb/ream."""
for _definition in ("gsm = gram / meter ** 2", "fpm = foot / minute", "mpm = meter / minute",
                    "ream = 3000 * foot ** 2"):
    ureg.define(_definition)

ANGLE = "angle"
"""Pseudo-dimension for angles: strings in any angle unit, plain numbers in radians."""

DIMENSIONLESS = ""

# dimensionality -> (noun phrase, example for the message, SI unit shown in messages)
_DESCRIPTIONS: dict[str, tuple[str, str, str]] = {
    "[length]": ("a length", '"50 um", or a number in m', "m"),
    "[mass]/[length]**3": ("a density", '"500 kg/m^3", or a number in kg/m^3', "kg/m^3"),
    "[mass]/[length]**2": (
        "a mass per area (basis weight)",
        '"12 g/m^2", or a number in kg/m^2',
        "kg/m^2",
    ),
    "[mass]/[length]/[time]": ("a viscosity", '"20 Pa s", or a number in Pa s', "Pa s"),
    "[length]/[time]": ("a speed", '"1200 m/min", or a number in m/s', "m/s"),
    "[mass]/[time]**2": (
        "an energy per area, a force per length or a stiffness",
        '"150 N/m" or "150 J/m^2", or a number in N/m',
        "N/m",
    ),
    "[mass]*[length]/[time]**2": ("a force", '"0.5 N", or a number in N', "N"),
    "[mass]/[length]/[time]**2": (
        "a pressure or modulus",
        '"1 GPa", or a number in Pa',
        "Pa",
    ),
    "[time]": ("a time", '"1 ns", or a number in s', "s"),
    DIMENSIONLESS: ("a dimensionless number", 'e.g. 0.2 or "20 %"', ""),
    ANGLE: ("an angle", '"85 deg", or a number in rad', "rad"),
}

_NUMBER_RE = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*(.*?)\s*$")
# "m2" -> "m**2", "cm3" -> "cm**3" (unit part only, so "1e3" is untouched)
_BARE_POWER_RE = re.compile(r"(?<=[A-Za-zµμ])([23])(?![\d.])")
_PER_LENGTH_RE = re.compile(r"/\s*(\d+(?:\.\d+)?)\s*([A-Za-zµμ]+)\b(?!\s*\))")
"""A divisor with a number, as testers write a tension per strip width: N/15mm, N/50 mm."""
_NOT_FINITE_RE = re.compile(r"^\s*[+-]?(?:nan|inf(?:inity)?)\b", re.IGNORECASE)
"""A string of a NaN or an infinity, with or without a unit ("nan m", "inf", "-Infinity")."""
_REPLACEMENTS = {"²": "**2", "³": "**3", "·": "*", "⋅": "*", "×": "*"}
_UNIT_TEXT_RE = re.compile(r"^(?:1|[A-Za-zµμ%°(][\wµμ%°²³·⋅×*/^()\s.-]*)$")
"""What a unit may be written with: no second number in front, no sums, no '=' or ','."""


def _dimensionality(dimension: str) -> object:
    return ureg.get_dimensionality(dimension)


def _lookup(dimension: str) -> tuple[str, str, str] | None:
    if dimension == ANGLE:
        return _DESCRIPTIONS[ANGLE]
    wanted = _dimensionality(dimension)
    for dim, description in _DESCRIPTIONS.items():
        if dim != ANGLE and _dimensionality(dim) == wanted:
            return description
    return None


def describe_dimension(dimension: str) -> str:
    """Human phrase for an expected dimension, e.g. ``'a length (e.g. "50 um", ...)'``."""
    description = _lookup(dimension)
    if description is None:
        return f"a quantity of dimension {dimension}"
    noun, example, _ = description
    if example.startswith("e.g."):
        return f"{noun} ({example})"
    return f"{noun} (e.g. {example})"


def si_unit(dimension: str) -> str:
    """SI unit symbol used in messages for ``dimension`` (``""`` if dimensionless)."""
    description = _lookup(dimension)
    if description is None:
        return f"(SI units of {dimension})"
    return description[2]


def example_unit(dimension: str) -> str:
    """The unit of the example that messages give for ``dimension`` ("deg" for an angle, "um"
    for a length); empty if there is none."""
    description = _lookup(dimension) if dimension != DIMENSIONLESS else None
    if description is None:
        return ""
    quoted = re.search(r'"([^"]+)"', description[1])
    match = _NUMBER_RE.match(quoted.group(1)) if quoted else None
    return match.group(2) if match else ""


def rounded_up(value: float, step: float) -> float:
    """``value`` rounded up to a multiple of ``step`` (float noise of 1e-9 aside): a value a
    message can suggest that is enough as printed."""
    return math.ceil(value / step * (1.0 - 1e-9)) * step


def rounded_down(value: float, step: float) -> float:
    """``value`` rounded down to a multiple of ``step``: a most a message can suggest."""
    return math.floor(value / step * (1.0 + 1e-9)) * step


def shown_length(metres: float) -> str:
    """A length as a message shows it: in um below 1 mm, else in mm."""
    return f"{metres * 1e6:.4g} um" if metres < 1e-3 else f"{metres * 1e3:.4g} mm"


def format_value(value: object) -> str:
    """Format a raw scene value the way it would appear in TOML."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, int) and abs(value) >= 10**21:  # 1 and 400 zeros: its size
        big = decimal.Decimal(value)
        return f"{big:.6e} (an integer of {big.adjusted() + 1} digits)"
    return repr(value)


def format_si(value: float, dimension: str) -> str:
    """Format an SI value with its unit, e.g. ``'5e-07 m'``; angles also in degrees."""
    if dimension == ANGLE:
        return f"{value:.6g} rad ({math.degrees(value):.6g} deg)"
    unit = si_unit(dimension)
    return f"{value:.6g} {unit}" if unit else f"{value:.6g}"


def format_like(value: float, dimension: str, given: object) -> str:
    """:func:`format_si`, and also in the unit of the scene value ``given`` if it has one
    (a limit next to a "5500 fpm": ``'25.4 m/s = 5000 fpm'``)."""
    shown = format_si(value, dimension)
    match = _NUMBER_RE.match(given) if isinstance(given, str) else None
    if match is None or not match.group(2) or dimension == ANGLE:
        return shown
    try:
        unit = to_si(f"1 {match.group(2)}", dimension, "unit")
    except SceneError:
        return shown
    if unit == 1.0:  # given in SI already
        return shown
    return f"{shown} = {value / unit:.6g} {match.group(2)}"


def _normalise_unit(unit: str) -> str:
    for old, new in _REPLACEMENTS.items():
        unit = unit.replace(old, new)
    unit = _PER_LENGTH_RE.sub(r"/(\1 \2)", unit)  # N/15mm: per 15 mm, not (N/15) mm
    return _BARE_POWER_RE.sub(r"**\1", unit)


def _quantity(magnitude: float, unit: str):
    """``magnitude`` in ``unit``; a unit with a number in it (N/(50 mm)) as an expression."""
    try:
        return ureg.Quantity(magnitude, unit)
    except pint.UndefinedUnitError:
        raise
    except Exception:
        if not re.search(r"\d", unit.replace("**2", "").replace("**3", "")):
            raise
        quantity = magnitude * ureg.parse_expression(unit)
        if not isinstance(quantity, pint.Quantity):
            raise
        return quantity


def to_si(value: object, dimension: str, key: str, source: str | None = None) -> float:
    """Convert a scene value to an SI float (angles to radians).

    ``dimension`` is a pint dimensionality string (``"[length]"``, ``"[mass]/[length]**3"``,
    ``""`` for dimensionless) or :data:`ANGLE`. Plain numbers (and unit-less numeric strings)
    are taken as SI. ``key`` (e.g. ``"[web] thickness"``) and ``source`` (file name) only
    serve the error message. Raises :class:`SceneError` on any problem.
    """
    expected = describe_dimension(dimension)
    try:
        if isinstance(value, bool):
            raise _ConversionError(f"expected {expected}, not a boolean")
        if isinstance(value, int | float):
            try:
                number = float(value)
            except OverflowError:  # an int beyond the floats (10**400)
                number = math.inf
        elif isinstance(value, str):
            number = _parse_string(value, dimension, expected)
        else:
            raise _ConversionError(f"expected {expected}")
        if not math.isfinite(number):
            raise _ConversionError(_not_finite(expected))
    except _ConversionError as problem:
        prefix = f"{source}: " if source else ""
        raise SceneError(f"{prefix}{key} = {format_value(value)}: {problem}") from None
    return number


def is_bare_number(raw: object) -> bool:
    """A number without a unit: a TOML number, or a string of one (``"80"``), read in SI."""
    if isinstance(raw, bool):
        return False
    if isinstance(raw, (int, float)):
        return True
    match = _NUMBER_RE.match(raw) if isinstance(raw, str) else None
    return bool(match) and not match.group(2)


class _ConversionError(Exception):
    """Internal: reason a value could not be converted."""


def _not_finite(expected: str) -> str:
    """The reason given for a NaN or an infinity."""
    return f"expected {expected}; the value must be a finite number"


def _parse_string(text: str, dimension: str, expected: str) -> float:
    match = _NUMBER_RE.match(text)
    if match is None and _NOT_FINITE_RE.match(text):
        raise _ConversionError(_not_finite(expected))
    if match is None:
        raise _ConversionError(f'cannot read it as "<number> <unit>"; expected {expected}')
    magnitude = float(match.group(1))
    unit_text = match.group(2)
    if re.match(r"[,.]\d", unit_text):
        raise _ConversionError(f"write the decimal with a point ("
                               f"\"{match.group(1)}.{unit_text[1:]}\"); expected {expected}")
    if unit_text and not _UNIT_TEXT_RE.match(unit_text):
        raise _ConversionError(f'cannot read it as "<number> <unit>" (one number, then its '
                               f"unit); expected {expected}")
    unit = _normalise_unit(unit_text)
    if not unit:
        return magnitude  # a unit-less numeric string is a plain SI number
    try:
        quantity = _quantity(magnitude, unit)
    except pint.UndefinedUnitError:
        raise _ConversionError(f"unknown unit {unit_text!r}; expected {expected}") from None
    except Exception:  # pint raises assorted errors on malformed unit expressions
        raise _ConversionError(
            f"cannot parse the unit {unit_text!r}; expected {expected}"
        ) from None
    base = quantity.to_base_units()
    try:  # pint takes angles for dimensionless: an angle must be in radians to the power 1
        if dimension == ANGLE:
            if base.units != ureg.radian:
                raise pint.DimensionalityError(quantity.units, "radian")
            return float(base.magnitude)
        if dimension == DIMENSIONLESS:
            if base.units != ureg.dimensionless:
                raise pint.DimensionalityError(quantity.units, "dimensionless")
            ratios = [power for name, power in quantity.unit_items()
                      if ureg.Unit(name).dimensionless]
            if sum(abs(power) for power in ratios) > 1:  # "20 %%": 0.002, not 0.2
                raise _ConversionError(
                    f"{unit_text!r} is a product of ratios, so this would be "
                    f"{float(base.magnitude):g}; give one ratio unit, e.g. "
                    f"\"{match.group(1)} %\"")
            return float(base.magnitude)
        if quantity.dimensionality != _dimensionality(dimension):
            raise pint.DimensionalityError(quantity.units, dimension)
        return float(quantity.to_base_units().magnitude)
    except pint.DimensionalityError:
        raise _ConversionError(f"expected {expected}, got {unit_text!r}") from None
