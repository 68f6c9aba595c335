"""Exploring configurations: parameter sweeps, gain tuning and regions of attraction.

* :mod:`robotfb.explore.spec`: ``--vary KEY=SPEC`` parsing and the points of a sweep;
* :mod:`robotfb.explore.runner`: tasks of runs in this process, local processes or Dask;
* :mod:`robotfb.explore.store`: the rows on disk (CSV / Parquet), for ``--resume``;
* :mod:`robotfb.explore.sweep`, :mod:`robotfb.explore.tune`, :mod:`robotfb.explore.roa`.
"""
