"""Views of results: labels with units, figure layout checks, the 3-D animation and reports.

- :mod:`robotfb.view.labels`: the one table of readable names and units of keys and metrics;
- :mod:`robotfb.view.overlap`: legends placed off the data and the check that they are;
- :mod:`robotfb.view.scene`: the robot of a run as Pinocchio models with visual geometry;
- :mod:`robotfb.view.animation`: ``robotfb animate``, a self-contained offline 3-D view;
- :mod:`robotfb.view.report`: ``robotfb report``, one HTML page of a run, sweep or comparison;
- :mod:`robotfb.view.browser`: the pages checked in headless Chromium (tests, docs).
"""
