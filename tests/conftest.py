"""The tests run the libraries' own thread pools (OpenMP, BLAS) on one thread, as a campaign's
workers do (:data:`lad.evaluate.campaign.engine.executors.SINGLE_THREAD_ENV`), and so do the commands the tests
start as subprocesses. On a busy 2-core machine a pool's spinning threads can make one test take minutes instead
of seconds: the cross-validated gradient-boosting search took 2,093 s beside a prioritised campaign, and 17 s
(one thread) against 30 s (two) at a load of 8. A value already set in the environment is kept."""
import os

from threadpoolctl import threadpool_limits

from lad.evaluate.campaign.engine.executors import SINGLE_THREAD_ENV

for _name, _value in SINGLE_THREAD_ENV.items():
    os.environ.setdefault(_name, _value)
if os.environ["OMP_NUM_THREADS"] == "1":  # numpy's BLAS was loaded by the import above, before the environment said so
    threadpool_limits(limits=1)
