"""``python -m mr_gym``: the main job (:mod:`mr_gym.demo`)."""

from mr_gym.demo import main

main()
