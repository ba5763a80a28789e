"""The thesis' experiments as campaign experiment kinds, each registered with
:func:`~lad.evaluate.campaign.engine.experiment.register_experiment_kind` on import of its module (importing
this package registers them all):

- ``assistive`` — drivers × assistants, the four assistive metrics per lap (§5.4.3–5.4.4; :mod:`.assistive`);
- ``demonstrations`` — recorded demonstrations and their dataset (:mod:`.demonstrations`);
- ``lad`` — learned assistants, tables 5.1–5.3 and fig. 5.10 (:mod:`.learned`);
- ``validation_sets``, ``training_courses`` — generalisation, figs. 5.7 and 5.8 (:mod:`.generalisation`);
- ``reducers_grid`` — table 4.2 (:mod:`.reducers_grid`);
- ``corrections`` — rounds of learning from the demonstrator's takeovers (:mod:`.corrections`, its jobs
  :mod:`.corrections_plan`).

Shared by them: the learning pipeline's jobs (:mod:`.pipeline`), statistics (:mod:`.stats`), report tables
(:mod:`.tables`) and the thesis' reference numbers (:mod:`.references`).
"""

from lad.evaluate.campaign.experiments import (  # noqa: F401  (they register themselves)
    assistive,
    corrections,
    demonstrations,
    generalisation,
    learned,
    reducers_grid,
)
