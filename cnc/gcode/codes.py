"""The G/M code tables: modal groups (LinuxCNC numbering) and the codes refused with a reason.

Codes are keyed by their canonical text without the letter: ``"1"``, ``"90.1"``, ``"6.2"``.
"""

from __future__ import annotations

# --- G codes: key -> modal group (0 = non-modal) ---------------------------------------------------
G_GROUPS: dict[str, int] = {
    "0": 1, "1": 1, "2": 1, "3": 1, "5": 1, "5.1": 1, "5.2": 1, "5.3": 1, "6.2": 1, "38.2": 1, "38.3": 1, "38.4": 1, "38.5": 1,
    "33": 1, "33.1": 1, "76": 1, "73": 1, "81": 1, "82": 1, "83": 1, "84": 1, "85": 1, "86": 1, "87": 1, "88": 1, "89": 1,
    "80": 9,          # cancels a canned cycle (LinuxCNC's group 1; kept apart so 'G80 G0' is one block)
    "4": 0, "10": 0, "28": 0, "28.1": 0, "30": 0, "30.1": 0, "52": 0, "53": 0, "92": 0, "92.1": 0, "92.2": 0, "92.3": 0,
    "17": 2, "18": 2, "19": 2,
    "90": 3, "91": 3,
    "90.1": 4, "91.1": 4,
    "93": 5, "94": 5,
    "20": 6, "21": 6,
    "40": 7, "41": 7, "42": 7, "41.1": 7, "42.1": 7,
    "43": 8, "43.1": 8, "49": 8,
    "96": 14, "97": 14,
    "7": 15, "8": 15,
    "98": 10, "99": 10,
    "54": 12, "55": 12, "56": 12, "57": 12, "58": 12, "59": 12, "59.1": 12, "59.2": 12, "59.3": 12,
    "61": 13, "61.1": 13, "64": 13,
}

MOTION = {"0", "1", "2", "3", "5", "5.1", "5.2", "6.2", "38.2", "38.3", "38.4", "38.5", "33", "33.1", "76", "73", "81", "82", "83", "84", "85", "86", "87", "88", "89"}
"""Group-1 codes that move (G5.3 ends a G5.2 block)."""

AXIS_USERS = {"10", "28", "30", "52", "92"}
"""Non-modal codes that consume the block's axis words (cannot share a block with a motion code)."""


def _refuse(keys: str, reason: str) -> dict[str, str]:
    return {k: reason for k in keys.split()}


G_REFUSED: dict[str, str] = {
    **_refuse("15 16", "Fanuc polar coordinates G15/G16 are not supported yet"),
    **_refuse("17.1 18.1 19.1", "UVW planes G17.1/G18.1/G19.1 are not supported yet"),
    **_refuse("43.2", "additional tool length offsets G43.2 are not supported yet"),
    **_refuse("74", "the left-hand tapping cycle G74 is not supported yet"),
    **_refuse("95", "feed per revolution G95 is not supported yet (use G94 units per minute)"),
    **_refuse("70 71", "G70/G71 (MillMaster inch/metric, or Fanuc lathe cycles) are not supported yet; "
                       "use G20/G21"),
}

# --- M codes: key -> modal group ------------------------------------------------------------------
M_GROUPS: dict[str, int] = {
    "0": 4, "1": 4, "2": 4, "30": 4,
    "6": 6, "61": 6,
    "62": 5, "63": 5, "64": 5, "65": 5, "66": 5, "67": 5, "68": 5,
    "48": 9, "49": 9, "50": 9, "51": 9, "52": 9, "53": 9,
    "70": 11, "71": 11, "72": 11, "73": 11,
    "3": 7, "4": 7, "5": 7, "19": 7,
    "7": 8, "8": 8, "9": 8,
    "98": 10, "99": 10,
}

M_REFUSED: dict[str, str] = {
    **_refuse("60", "pallet change M60 is not supported yet"),
}

STOPS = {"0": "M0", "1": "M1", "2": "M2", "30": "M30"}

# --- letters ----------------------------------------------------------------------------------------
LETTERS = set("ABCDEFGHIJKLMNPQRSTUVWXYZ")
"""Word letters the interpreter understands."""

LETTER_REFUSED: dict[str, str] = {
    "O": "O-word control flow and subroutines are not supported yet",
}


def code_key(number: str) -> str | None:
    """Canonical key of a G/M number text: ``'01'`` -> ``'1'``, ``'90.10'`` -> ``'90.1'``; None if invalid.

    Like LinuxCNC, a code has at most one decimal place that matters (``G1.0`` is ``G1``).
    """
    if number[:1] in "+-":
        return None
    value = float(number)
    tenths = round(value * 10.0)
    if abs(value * 10.0 - tenths) > 1e-6:
        return None
    whole, frac = divmod(tenths, 10)
    return f"{whole}" if frac == 0 else f"{whole}.{frac}"
