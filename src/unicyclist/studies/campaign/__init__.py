"""Monte Carlo campaigns: thousands of rides on Dask, resumable, exact, with a success map.

A campaign (spec: :mod:`unicyclist.studies.campaign.spec`) runs the ``ride`` scenario
``runs`` times with the quantities of its ``[vary]`` table drawn per run. The work is
cut into chunks of ``chunk`` consecutive run ids; each chunk is one Dask task of plain
data (:func:`~unicyclist.studies.campaign.runs.run_chunk`), in which the worker rebuilds
the simulation and runs the compiled batch kernel over the chunk. The driver
(:mod:`~unicyclist.studies.campaign.driver`) commits each chunk's rows as one parquet file
written atomically (:mod:`~unicyclist.studies.campaign.store`), so that

* rerunning the same command on the same folder skips the committed chunks (resume), after
  checking that the folder holds this very campaign (spec, robot, design, firmware bytes,
  package version) and that every part is intact;
* the dataset sorted by ``run_id`` is the same bit for bit after a resume, with 1 or N
  workers, or on a cluster: a run's randomness comes from ``(seed, run_id)`` alone and
  runs do not interact;
* a worker lost mid-campaign costs only its tasks, which Dask runs again elsewhere.

The modules, one concern each:

======================  ================================================================
``spec``                the spec file, checked; :meth:`CampaignSpec.run` turns a run id
                        into its robot, conditions, friction and seed (:class:`Run`)
``runs``                a chunk of runs on a worker, one run again with histories
``store``               the folder: lock, identity, atomic parts, checks on resume
``cluster``             the local Dask cluster or a scheduler, bounded waits
``driver``              :func:`run_campaign`: resume, execute, summarise, report
``summary``             success rates with Wilson intervals per band, failure causes
``report``              ``index.html`` and the side-by-side maps of several campaigns
======================  ================================================================

Outputs in the campaign folder: ``spec.toml`` (the spec as run), ``campaign.json`` (what
determines the dataset, for resume checks), ``runs.parquet/`` (the dataset, one file per
chunk), ``summary.json`` (success rates with 95 % Wilson intervals overall and per band
of each varied quantity, failure causes) and ``index.html`` (success maps, failure
causes, worst cases with the command that reruns each with full histories).
"""

from __future__ import annotations

from unicyclist.studies.campaign.cluster import check_scheduler, dask_client
from unicyclist.studies.campaign.driver import CampaignResult, run_campaign
from unicyclist.studies.campaign.report import (
    failure_causes,
    rerun_command,
    success_map,
    success_maps,
    write_report,
)
from unicyclist.studies.campaign.runs import (
    _WORKER_SIMS,  # noqa: F401 (the worker's cache; benchmarks clear it between controllers)
    OUTCOMES,
    ROW_FIELDS,
    outcome_of,
    rerun,
    run_chunk,
    sim_fields,
)
from unicyclist.studies.campaign.spec import (
    EXAMPLE,
    QUANTITIES,
    CampaignError,
    CampaignSpec,
    Distribution,
    Run,
    Success,
    load_campaign,
    loads_campaign,
)
from unicyclist.studies.campaign.store import CampaignStore
from unicyclist.studies.campaign.summary import summarise, wilson

__all__ = [
    "EXAMPLE",
    "OUTCOMES",
    "QUANTITIES",
    "ROW_FIELDS",
    "CampaignError",
    "CampaignResult",
    "CampaignSpec",
    "CampaignStore",
    "Distribution",
    "Run",
    "Success",
    "check_scheduler",
    "dask_client",
    "failure_causes",
    "load_campaign",
    "loads_campaign",
    "outcome_of",
    "rerun",
    "rerun_command",
    "run_campaign",
    "run_chunk",
    "sim_fields",
    "success_map",
    "success_maps",
    "summarise",
    "wilson",
    "write_report",
]
