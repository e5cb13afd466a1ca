"""Monte-Carlo campaigns on Dask: a law and plant over a parameter grid × many starts, written as Parquet.

A campaign (:class:`CampaignSpec`, usually read with :func:`load_spec` from TOML) is cut into tasks, one grid cell
× one chunk of starts each run as one batched ``simulate``; :func:`run_campaign` runs them on a Dask client
(a ``LocalCluster`` by default), writes one Parquet file per task and a per-cell summary, and resumes from what a
previous run into the same directory wrote.
"""

from nonholo_ctrl.campaign.runner import SERIAL, CampaignResult, campaign_starts, dask_client, run_campaign
from nonholo_ctrl.campaign.seeds import task_seed
from nonholo_ctrl.campaign.spec import CampaignSpec, SpecError, StartSpec, from_dict, load_spec, validate
from nonholo_ctrl.campaign.tasks import Task, make_tasks, run_task, simulate_task

__all__ = [
    "SERIAL",
    "CampaignResult",
    "CampaignSpec",
    "SpecError",
    "StartSpec",
    "Task",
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
