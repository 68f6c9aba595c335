"""Stock robots for robotfb from example-robot-data, registered as ``robotfb.robots`` plugins."""

from robotfb_stock.locate import robots_dir

__all__ = ["robots_dir"]
