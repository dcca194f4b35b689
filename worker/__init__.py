"""slipevo.worker: the evolution engine of SPEC §5.

Modules (Ray is imported only by :class:`worker.evaluators.RayEvaluator`):

- :mod:`worker.operators` — pure genetic operators: ``random_genomes``, ``two_point_crossover``,
  ``mutate``, ``rank``;
- :mod:`worker.ga` — one generation (``next_generation``, ``composition``) and the loop
  (``initial_state``, ``step``, ``evolve``);
- :mod:`worker.settings` — ``EvolutionSettings``;
- :mod:`worker.state` — ``GAState`` and its exact JSON form, ``save_checkpoint``,
  ``load_checkpoint``;
- :mod:`worker.fitness` — ``Fitness`` and ``Criterion``;
- :mod:`worker.evaluators` — the ``Evaluator`` seam: ``LocalEvaluator``, ``RayEvaluator``,
  ``CachingEvaluator``.
"""
