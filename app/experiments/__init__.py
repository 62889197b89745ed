"""The paper's experiments (section 5) and an operator study, in simulated time.

- ``learning-camera experiment paper`` (:mod:`app.experiments.paper_experiment`): the
  course of section 5.2 run twice, the 0-state experiment (Table 2) and the learning
  experiment with an emulated operator (Table 3, Fig. 6), on the real controller loop.
- ``learning-camera experiment operators`` (:mod:`app.experiments.operator_study`):
  simulated operators with hidden preferences, several learners compared on the same
  seeded visits.

Everything is clock-free: Algorithm 1 (:class:`app.loop.learning_camera.LearningCamera`)
is stepped in a loop at the control period, faster than real time.
"""
