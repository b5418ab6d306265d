"""Monte-Carlo dispersion campaigns: specs, chunked resumable runs, statistics and plots.

The flow: a :class:`Spec` (a TOML file, :func:`load_spec`) says what varies and how, and
what is simulated; :func:`run_campaign` runs its samples in chunks into a folder, on this
process, local processes or Dask (:func:`dask_executor`), resumably; :func:`load_campaign`
reads the folder back as one table; :func:`campaign_summary` and :func:`campaign_figure`
give its statistics and its footprint.

- :mod:`~symdyn.montecarlo.spec`, :mod:`~symdyn.montecarlo.dispersion`,
  :mod:`~symdyn.montecarlo.distributions`, :mod:`~symdyn.montecarlo.seeds`: the spec, what
  varies, the distributions, per-sample reproducible draws;
- :mod:`~symdyn.montecarlo.engines`, :mod:`~symdyn.montecarlo.propagate`: the batch kernel
  or NumPy, segments, terminal events, per-sample status;
- :mod:`~symdyn.montecarlo.runner`, :mod:`~symdyn.montecarlo.storage`,
  :mod:`~symdyn.montecarlo.chunkfile`, :mod:`~symdyn.montecarlo.scaleout`: chunks, executors,
  the folder format (a Parquet dataset); :mod:`~symdyn.montecarlo.convert`
  (:func:`convert_campaign`): a folder of the older NPZ format, rewritten as Parquet;
- :mod:`~symdyn.montecarlo.stats`, :mod:`~symdyn.montecarlo.footprint`,
  :mod:`~symdyn.montecarlo.constant`, :mod:`~symdyn.montecarlo.plots`,
  :mod:`~symdyn.montecarlo.report`: statistics, ellipses, columns constant to rounding,
  figures.
"""

from __future__ import annotations

from .comparison import FootprintComparison as FootprintComparison
from .comparison import compare_footprints as compare_footprints
from .control import ControlSpec as ControlSpec
from .convert import convert_campaign as convert_campaign
from .engines import KernelEngine as KernelEngine
from .engines import LinearLaw as LinearLaw
from .engines import NumpyEngine as NumpyEngine
from .engines import select_engine as select_engine
from .lincov import LinCov as LinCov
from .lincov import lincov as lincov
from .noise import NoiseSource as NoiseSource
from .noise import NoiseSpec as NoiseSpec
from .plots import plot_footprint as plot_footprint
from .plots import plot_histograms as plot_histograms
from .plots import report_figure as report_figure
from .propagate import STATUS as STATUS
from .propagate import Outcome as Outcome
from .propagate import propagate as propagate
from .reference import fit_reference as fit_reference
from .reference import scaled_variable_text as scaled_variable_text
from .report import campaign_figure as campaign_figure
from .report import campaign_summaries as campaign_summaries
from .report import campaign_summary as campaign_summary
from .runner import CampaignRun as CampaignRun
from .runner import run_campaign as run_campaign
from .scaleout import dask_executor as dask_executor
from .spec import Choice as Choice
from .spec import Constant as Constant
from .spec import Dispersion as Dispersion
from .spec import Normal as Normal
from .spec import Spec as Spec
from .spec import TruncatedNormal as TruncatedNormal
from .spec import Uniform as Uniform
from .spec import load_spec as load_spec
from .stats import Ellipse as Ellipse
from .stats import Summary as Summary
from .stats import ellipse_scale as ellipse_scale
from .stats import footprint_ellipses as footprint_ellipses
from .stats import sigma_probability as sigma_probability
from .stats import summarize as summarize
from .storage import CampaignData as CampaignData
from .storage import load_campaign as load_campaign

__all__ = [
    "STATUS", "CampaignData", "CampaignRun", "Choice", "Constant", "ControlSpec", "Dispersion",
    "Ellipse", "FootprintComparison", "LinCov", "LinearLaw", "KernelEngine", "NoiseSource",
    "NoiseSpec", "Normal", "NumpyEngine", "Outcome", "Spec", "Summary",
    "TruncatedNormal", "Uniform", "campaign_figure", "campaign_summaries", "campaign_summary",
    "convert_campaign", "dask_executor", "ellipse_scale", "fit_reference", "footprint_ellipses",
    "load_campaign",
    "lincov", "load_spec", "plot_footprint",
    "plot_histograms", "propagate", "report_figure", "run_campaign", "select_engine",
    "scaled_variable_text", "sigma_probability", "summarize",
]  # fmt: skip
