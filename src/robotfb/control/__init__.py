"""The controllers: the paper's model-based task-space controller (37) (:mod:`.task_space`,
:mod:`.paper`, its gains :mod:`.gains`), the other built-in laws and their shared block
(:mod:`.base`)."""
