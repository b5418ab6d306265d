"""symdyn.montecarlo.comparison and ``symdyn montecarlo compare``.

References: two double-integrator campaigns whose initial speed is dispersed with standard
deviations 1 and 2, so that every sample's end state is x0 + v0 t exactly and the true std
ratio is 2; the F distribution's interval (scipy) for the ratio of two normal variances.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from scipy import stats

from symdyn import load_model
from symdyn.cli import main
from symdyn.errors import CampaignError
from symdyn.montecarlo import load_campaign, load_spec, run_campaign
from symdyn.montecarlo.comparison import CONFIDENCE, compare_footprints

N = 2000


def _spec(std: float) -> dict:
    return {"seed": 4, "simulation": {"dt": 0.1, "t_final": 1.0},
            "x0": {"x": {"dist": "normal", "mean": 0.0, "std": 0.5},
                   "v": {"dist": "normal", "mean": 1.0, "std": std}},
            "report": {"footprint": ["x", "v"]}}  # fmt: skip


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    root = tmp_path_factory.mktemp("compare")
    di = load_model("double_integrator")
    for name, std in (("narrow", 1.0), ("wide", 2.0)):
        run_campaign(di, load_spec(_spec(std)), N, root / name, progress=False,
                     backend="numpy")  # fmt: skip
    return root / "narrow", root / "wide"


def test_the_ratio_and_its_interval(folders):
    narrow, wide = (load_campaign(f) for f in folders)
    c = compare_footprints([narrow, wide], ["narrow", "wide"])
    assert c.names == ("x", "v") and c.units == ("m", "m/s")
    v = np.asarray(wide.columns["v"])
    assert c.std[1, 1] == pytest.approx(np.std(v, ddof=1), rel=1e-15)
    assert c.ratio[1, 1] == pytest.approx(c.std[1, 1] / c.std[0, 1], rel=1e-15)
    assert c.low[1, 1] < 2.0 < c.high[1, 1]  # the true ratio (v's std 2 against 1)
    f = stats.f.ppf(1 - (1 - CONFIDENCE) / 2, N - 1, N - 1)
    assert c.low[1, 1] == pytest.approx(c.ratio[1, 1] / np.sqrt(f), rel=1e-12)
    # x at the end is x0 + v0 t (t = 1 s): its std is sqrt(0.25 + std_v^2) in each
    assert c.std[0, 0] == pytest.approx(np.sqrt(1.25), rel=0.05)  # 5 %: 2000 samples' noise
    assert (c.low[0], c.high[0]) == (pytest.approx([1, 1]), pytest.approx([1, 1]))
    assert "narrow" in c.to_text() and json.dumps(c.to_dict())


def test_bad_comparisons_are_refused(folders):
    narrow = load_campaign(folders[0])
    with pytest.raises(CampaignError, match="two campaigns or more"):
        compare_footprints([narrow])
    with pytest.raises(CampaignError, match="1 labels for 2"):
        compare_footprints([narrow, narrow], ["a"])
    with pytest.raises(CampaignError, match="no column 'zz'"):
        compare_footprints([narrow, narrow], ["a", "b"], footprint=("x", "zz"))


def test_the_command_prints_writes_the_figure_and_refuses_bad_usage(folders, tmp_path):
    runner = CliRunner()
    args = ["montecarlo", "compare", *map(str, folders)]
    result = runner.invoke(main, [*args, "--format", "json", "--plot", str(tmp_path / "c.png")])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert [c["label"] for c in out["campaigns"]] == ["narrow", "wide"]
    assert (tmp_path / "c.png").stat().st_size > 0
    for bad, message in ((args[:3], "two campaigns or more"),
                         ([*args, "--label", "a"], "1 labels for 2"),
                         ([*args, "--footprint", "x"], "two column names"),
                         ([*args[:3], str(tmp_path)], "not a campaign")):  # fmt: skip
        result = runner.invoke(main, bad)
        assert result.exit_code == 2 and message in result.output, result.output
