"""The campaign's job kinds, each registered with :func:`~lad.evaluate.campaign.engine.job.register_job_kind`
on import of its module (importing this package registers them all):

- ``collect``, ``build_dataset`` — record demonstrations, build a LAD dataset (:mod:`.record`);
- ``evaluate`` — laps of a driver with an assistant, the assistive metrics per lap (:mod:`.laps`);
- ``train``, ``select_model`` — fit GLAD or a baseline, keep the best (:mod:`.train`; the ``learned`` assistant);
- ``oversee``, ``select_closed_loop`` — laps with a demonstrator taking over, learning from corrections
  (:mod:`.oversee`);
- ``generate_driver`` — a generated disability calibrated to a severity (:mod:`.drivers`).

:mod:`.sizing` estimates the size of these jobs before a campaign runs.
"""

from lad.evaluate.campaign.jobs import drivers, laps, oversee, record, train  # noqa: F401  (they register)
