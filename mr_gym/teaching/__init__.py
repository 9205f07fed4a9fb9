"""The teaching helpers around the notebooks in ``notebooks/``, one module a job:

- :mod:`mr_gym.teaching.widgets`: ``explore``, a drawing shown still at a few settings and live under sliders;
- :mod:`mr_gym.teaching.exercises`: ``check_exercise_C_K``, the exercises' self-checks;
- :mod:`mr_gym.teaching.handout`: ``python -m mr_gym.teaching.handout``, the students' copies (``make handout``);
- :mod:`mr_gym.teaching.notebooks`: ``execute``, the one way the tests, the course site and a handout's check
  run a notebook.

Nothing is imported here: each module is imported on its own, and none of them loads the environments.
"""
