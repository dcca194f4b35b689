"""slipevo.worker: the evolution engine of SPEC §5 and the analyses of one rule set, both on
the kernel of :mod:`sim`; used by the CLI's local commands and by the service's job worker.

Modules (Ray is imported only when a Ray runner or evaluator is made, :mod:`worker.runners`;
Matplotlib only by :mod:`worker.plots`):

- :mod:`worker.operators` — pure genetic operators: ``random_genomes``, ``two_point_crossover``,
  ``mutate``, ``rank``;
- :mod:`worker.ga` — one generation (``next_generation``, ``composition``) and the loop
  (``initial_state``, ``step``, ``evolve``);
- :mod:`worker.settings` — ``EvolutionSettings``;
- :mod:`worker.state` — ``GAState`` and its exact JSON form, ``save_checkpoint``,
  ``load_checkpoint``;
- :mod:`worker.fitness` — ``Fitness``, ``Criterion`` and the terrain ``Aggregate``;
- :mod:`worker.evaluators` — the ``Evaluator`` seam: ``LocalEvaluator``, ``RayEvaluator``,
  ``CachingEvaluator``;
- :mod:`worker.runners` — lane runners (``LocalRunner``, ``RayRunner``) that run batches of
  lanes here or as Ray tasks, for the evaluators and the analyses;
- :mod:`worker.analyses` — ``AnalysisSpec`` and ``run_analysis``: stability map, step sweep,
  ablation, trajectory, one module each (its result model, run, budget and options), read into
  ``ANALYSES``;
- :mod:`worker.results` — the typed results of generations and runs (their JSON is what the
  service stores);
- :mod:`worker.budget` — the work budget of an evolution or an analysis, from its settings;
- :mod:`worker.plots` — the figures, drawn from typed results;
- :mod:`worker.run` — the evaluator and lane runner of a ``workers`` choice, and the best rule
  set's record.
"""
