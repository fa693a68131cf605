"""Wheel-rail contact geometry (rigid contact, SI units, track frame x forward, y left, z up).

- :mod:`railcore.geometry.cone_knife_edge`: the exact 3-D contact of a conical tread on a
  knife-edge rail (:func:`~railcore.geometry.cone_knife_edge.cone_rail_contact`), complex-step safe;
- :mod:`railcore.geometry.profile_contact`: the 2-D contact search of a wheelset on real profiles
  (:func:`~railcore.geometry.profile_contact.wheelset_contact`) and its cached table over the lateral
  displacement with jump and two-point detection
  (:func:`~railcore.geometry.profile_contact.contact_table`, ``ContactTable``);
- :mod:`railcore.geometry.table_splines`: cubic splines of a contact table between its jumps, the
  interpolation both models use;
- :mod:`railcore.geometry.yawed_contact`: the contact of a yawed wheelset by the contact trace line
  (:func:`~railcore.geometry.yawed_contact.yawed_contact`), the 3-D twin of the 2-D tables.

See ``docs/profile_contact.md`` and ``docs/linkage.md``.
"""
