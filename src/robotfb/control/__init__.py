"""The model-based task-space tracking controller (37) and its gains."""

from robotfb.control.gains import Gains
from robotfb.control.task_space import TaskContext, TaskSpaceController

__all__ = ["Gains", "TaskContext", "TaskSpaceController"]
