"""Theorem 1 of the paper: its sufficient gain conditions (48), (51), (52) and alpha > 1/(2 kn)
as a sound verdict (:mod:`~robotfb.theorem.conditions`, the verdict types in
:mod:`~robotfb.theorem.verdict`), the certified bounds of the planar arm
(:mod:`~robotfb.theorem.certified` over :mod:`~robotfb.theorem.interval` enclosures and
:mod:`~robotfb.theorem.bnb` branch and bound), sampled bounds for other robots
(:mod:`~robotfb.theorem.sampled`) and a gain suggestion (:mod:`~robotfb.theorem.suggest`)."""
