"""The output channels of the aeroelastic plant and of its linear models: one spelling, one order.

Every output of :class:`~aeroctrl.coupling.plant.NonlinearPlant` and of the coupled linear models
(:mod:`aeroctrl.coupling.linear.coupled`), and every gust-alleviation result, names its channels
from here, in this order.
"""

from __future__ import annotations

OUTPUTS = ("root_bending_strain", "root_torsion_strain", "tip_displacement_x",
           "tip_displacement_y", "tip_displacement_z", "tip_twist_deg", "lift")
"""The plant's outputs: root ``kappa_2`` (bending about y_B, 1/m; negative when the wing bends
up) and ``kappa_1`` (torsion, 1/m) at the root node of the starboard member (the "strains" of
thesis section 6.3), tip-node displacement in G (m), tip twist (deg, nose-up) and the
aerodynamic force along z_G (N)."""

STRUCTURAL_OUTPUTS = ("root_bending_strain", "root_torsion_strain", "tip_displacement_z")
"""The structural outputs of the linear models (and of the gust-alleviation runs), a selection
of :data:`OUTPUTS` in its order: the root strains (1/m) and the vertical tip displacement (m)."""

FLIGHT_OUTPUTS = ("body_velocity_x", "body_velocity_y", "body_velocity_z", "roll_rate",
                  "pitch_rate", "yaw_rate", "attitude_x", "attitude_y", "attitude_z",
                  "altitude", "load_factor")
"""The further outputs of a free-flying plant (:mod:`aeroctrl.coupling.plant_flight`): the body
velocity ``v_A`` (m/s) and rates ``omega_A`` (rad/s; ``pitch_rate`` nose-up) in A components,
the attitude rotation from the reference (rad, A components; ``attitude_y`` is the pitch
attitude, nose-up) -- the first nine spelled and ordered as the free-flying linear model's
rigid-body outputs (:data:`aeroctrl.coupling.linear.coupled.RIGID_BODY_OUTPUTS`) -- then the
altitude of the A origin (m, ``z_G``) and the load factor ``n_z`` (-)."""
