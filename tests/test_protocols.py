"""Protocols as an interface: a new protocol is one module that registers itself.

The protocol below is what a reader would write: its settings (a frozen dataclass), a plan (the
deposition plan, plus one row per commit of its own array) and its registry entry. Nothing
else in the package is edited, and the campaign, the store and the command line take it up.
Its physics is the deposition's (it only renames it), so its trial log must equal a
deposition campaign's bit for bit: that is the oracle.
"""

from dataclasses import dataclass

import numpy as np
import pytest

from mspackings.enumerate import Deposition, Scene
from mspackings.workflows import open_catalog, run_campaign
from mspackings.workflows._plans import BatchPlan
from mspackings.workflows._protocols import PROTOCOLS, ProtocolSpec, register, settings_options

from stores import assert_same_store

SCENE = Scene(n=3, width=2.65)


@dataclass(frozen=True)
class CountedDeposition(Deposition):
    """Deposition that also stores the trial count at each commit (a toy protocol).

    Parameters
    ----------
    max_steps : int
        Step budget of one trial.
    """

    name = "counted-deposition"


class CountedPlan(BatchPlan):
    def commit_rows(self, trials_done) -> dict:
        return {"trials_at_commit": np.int64(trials_done)}


@pytest.fixture
def counted():
    spec = register(ProtocolSpec(CountedDeposition.name, CountedDeposition, CountedPlan,
                                 lambda n, s: {"commits/trials_at_commit": ((), "int64", -1, None)}))
    yield spec
    del PROTOCOLS[spec.name]


@pytest.fixture
def threads():
    """In-process workers: they see the registration made in this process."""
    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as c:
        yield c


def test_a_registered_protocol_runs_a_campaign_with_its_own_arrays(tmp_path, counted, threads):
    run_campaign(SCENE, tmp_path / "counted", protocol=CountedDeposition(), client=threads,
                 max_trials=96, min_trials=96, batch_size=16, commit_interval=0)
    run_campaign(SCENE, tmp_path / "plain", protocol=Deposition(), client=threads,
                 max_trials=96, min_trials=96, batch_size=16, commit_interval=0)
    assert_same_store(tmp_path / "counted", tmp_path / "plain")
    a = open_catalog(tmp_path / "counted")
    assert a.attrs["protocol"]["name"] == "counted-deposition"
    rows = a.commits["trials_at_commit"]
    assert rows.size == a.attrs["n_commits"] and rows[-1] == 96
    np.testing.assert_array_equal(rows, a.commits["trials_done"])
    # resumed from its own store, by name
    result = run_campaign(None, tmp_path / "counted", client=threads, max_trials=128,
                          min_trials=128, batch_size=16, commit_interval=0)
    assert result.trials_done == 128
    assert open_catalog(tmp_path / "counted").commits["trials_at_commit"][-1] == 128


def test_the_command_line_offers_a_registered_protocol(counted):
    from mspackings.workflows.cli import build_parser
    args = build_parser().parse_args(["campaign", "s", "--protocol", "counted-deposition",
                                      "--max-steps", "1000"])
    assert args.protocol == "counted-deposition" and args.max_steps == 1000
    assert [o[0] for o in settings_options(CountedDeposition)] == ["max_steps", "time_step",
                                                                    "newton"]
