"""Monte-Carlo campaigns on Dask: a law and plant over a parameter grid × many starts, written as Parquet.

A campaign (:class:`CampaignSpec`, usually read with :func:`load_spec` from TOML) is cut into tasks, one grid cell
× one chunk of starts each run as one batched ``simulate``; :func:`run_campaign` runs them on a Dask client
(a loopback-only ``LocalCluster`` by default), writes one Parquet file per task stamped with its provenance and a
per-cell summary, and resumes from the task files a previous run of the same spec wrote (any other is recomputed).
Sizes are checked against :data:`LIMITS` before any work.
"""

from nonholo_ctrl.campaign.definition import CampaignSpec, SpecError, StartSpec, from_dict, load_spec, validate
from nonholo_ctrl.campaign.errors import FolderError, SchedulerError, WriteError
from nonholo_ctrl.campaign.limits import LIMITS, Limits
from nonholo_ctrl.campaign.runner import SERIAL, CampaignResult, campaign_starts, dask_client, run_campaign
from nonholo_ctrl.campaign.seeds import task_seed
from nonholo_ctrl.campaign.tasks import Task, make_tasks, run_task, simulate_task

__all__ = [
    "LIMITS",
    "SERIAL",
    "CampaignResult",
    "CampaignSpec",
    "FolderError",
    "Limits",
    "SchedulerError",
    "SpecError",
    "StartSpec",
    "Task",
    "WriteError",
    "campaign_starts",
    "dask_client",
    "from_dict",
    "load_spec",
    "make_tasks",
    "run_campaign",
    "run_task",
    "simulate_task",
    "task_seed",
    "validate",
]
