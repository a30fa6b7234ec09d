"""Classical planners as team policies: RRT* replanning (OMPL) and ORCA.

Each planner is a :class:`~sb3_robosoccer.evaluation.TeamPolicy`: called once per step
with the observations and the :class:`~sb3_robosoccer.world.WorldState` of every world,
it returns (B, A, 2) actions. Like the learned policy, it plans for each agent on its
own, treating obstacles, teammates in play and unassigned targets as discs.
"""
