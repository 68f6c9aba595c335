"""Analysis: run metrics, and the gain conditions (48), (51), (52) of Theorem 1."""
