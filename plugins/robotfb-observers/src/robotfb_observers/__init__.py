"""Joint-velocity observers for robotfb, registered through the ``robotfb.observers`` entry
point; each ships compiled kernels (:mod:`robotfb.kernels`), so it runs on robotfb's compiled
driver."""
