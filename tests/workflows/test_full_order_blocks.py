"""The state blocks of a full-order model (:func:`aeroctrl.workflows.models.full_order_model`)
about a trim: the wake-vertex states of the trimmed free-flying model come after the history
block, which keeps the size it has without them, and with a gust input the gust their vertices
carry comes last.

Case: ``models/swept_flying_wing.toml`` at 4 x 8 panels per side, 6-chord wake, 30 m/s,
with and without gravity (the trim needs gravity; without it the reference is the untrimmed,
undeformed aircraft, whose wake blocks vanish).
"""

from __future__ import annotations

import tomllib

from aeroctrl import load_case
from aeroctrl.io import SOURCE_ROOT
from aeroctrl.workflows.models import full_order_model


def _case(gravity: bool):
    raw = tomllib.loads((SOURCE_ROOT / "models" / "swept_flying_wing.toml").read_text())
    raw["aero"].update({"chordwise_panels": 4, "spanwise_panels": 8, "wake_chords": 6.0})
    raw["flight"]["gravity"] = gravity
    return load_case(raw)


def test_wake_vertex_states_follow_the_history_block():
    trimmed = full_order_model(_case(True), route="physical", cache=False)
    plain = full_order_model(_case(False), route="physical", cache=False)
    assert "wake_vertices" not in plain.blocks
    assert plain.blocks["history"][1] == plain.n_states
    lo, hi = trimmed.blocks["wake_vertices"]
    assert trimmed.blocks["history"] == plain.blocks["history"] and lo == plain.n_states
    assert (hi - lo) % 3 == 0 and hi > lo
    # with the gust input, the gust each carried wake vertex holds: one state per vertex, last
    assert trimmed.blocks["wake_gust"] == (hi, trimmed.n_states)
    assert trimmed.n_states - hi == (hi - lo) // 3
