"""The campaign engine: jobs keyed by a hash of their inputs (:mod:`.job`), their on-disk cache
(:mod:`.store`), the scheduler on local processes or Ray (:mod:`.executors`), campaign specs (:mod:`.spec`),
experiment kinds (:mod:`.experiment`), running and reporting a campaign (:mod:`.runner`, :mod:`.report`,
:mod:`.results`).

The engine knows no job kind and no experiment: those register themselves (:mod:`lad.evaluate.campaign.jobs`,
:mod:`lad.evaluate.campaign.experiments`) and import-linter keeps the engine from importing them.
"""
