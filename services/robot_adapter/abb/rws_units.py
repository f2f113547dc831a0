"""Degrees on the wire, radians inside — converted losslessly.

RAPID and RWS give joint angles in degrees. ``rad → deg → rad`` through float64 arithmetic
(``np.rad2deg`` then ``np.deg2rad``) moves an angle by up to a few ulps; written here as a decimal
of 30 significant digits computed in decimal arithmetic with π to 50 digits, and read back the
same way, the round trip is the identity on every finite double (the decimal is within 1e-29
relative of the exact value, far inside half an ulp). A controller reads the text as its own
``num`` (single precision on RobotWare); the emulators read it in full.
"""

from __future__ import annotations

from decimal import Context, Decimal

_PI = Decimal("3.14159265358979323846264338327950288419716939937510")
_CONTEXT = Context(prec=40)
_DIGITS = 30


def degrees_text(angle: float) -> str:
    """The angle ``angle`` (rad) as a decimal number of degrees, ``-`` and exponent allowed
    (e.g. ``-45.0000000000000000000000000000`` or ``5.72957795130823228646477218718E-6``)."""
    deg = _CONTEXT.divide(_CONTEXT.multiply(Decimal(float(angle)), Decimal(180)), _PI)
    return format(Context(prec=_DIGITS).plus(deg), "E" if deg != 0 and abs(deg) < Decimal("1e-3") else "f")


def radians_from_text(text: str) -> float:
    """A decimal number of degrees as rad, correctly rounded; ValueError for text that is not one."""
    try:
        deg = Decimal(text.strip())
    except ArithmeticError:
        raise ValueError(f"{text!r} is not a number of degrees") from None
    if not deg.is_finite():
        raise ValueError(f"{text!r} is not a finite number of degrees")
    return float(_CONTEXT.divide(_CONTEXT.multiply(deg, _PI), Decimal(180)))
