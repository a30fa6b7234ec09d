"""Shared foundations with no knowledge of the world: typed configs, atomic files and
output folders, and the actor-only SB3 algorithm base of the learners."""
