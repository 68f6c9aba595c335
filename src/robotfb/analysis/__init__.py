"""Analysis of runs: metrics (:mod:`~robotfb.analysis.metrics`) and the comparison of observers
on one scenario (:mod:`~robotfb.analysis.compare`, its tables in
:mod:`~robotfb.analysis.compare_format`)."""
