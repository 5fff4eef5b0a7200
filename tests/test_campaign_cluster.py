"""The local Dask cluster of a campaign admits only its own processes (issue 30.7): it
speaks TLS with certificates made for it alone, and serves no dashboard."""

from __future__ import annotations

import pytest

from unicyclist.studies.campaign.cluster import dask_client


@pytest.mark.slow
def test_local_cluster_refuses_a_stranger():
    from distributed import Client

    with dask_client(workers=1) as client:
        address = client.scheduler.address
        assert address.startswith("tls://127.0.0.1:")
        assert client.submit(sum, [1, 2]).result() == 3
        assert not client.dashboard_link or "8787" not in client.dashboard_link
        for stranger in (address, address.replace("tls://", "tcp://")):
            with pytest.raises(Exception):  # noqa: B017 - refused, whatever Dask's error type
                Client(stranger, timeout=3, set_as_default=False)


class _Fut:
    def __init__(self, crash: bool):
        self.crash = crash

    def result(self, timeout=None):
        from distributed import KilledWorker

        if self.crash:
            raise KilledWorker("ride", "tcp://worker", 0)
        return {}

    def release(self):
        pass


class _Client:
    """Submits a chunk and says whether it would end its worker: a run in ``bad`` does."""

    def __init__(self, bad: set[int]):
        self.bad, self.tried = bad, []

    def submit(self, fn, config, lo, hi, pure=False):
        self.tried.append((lo, hi))
        return _Fut(any(lo <= i < hi for i in self.bad))


@pytest.mark.parametrize(("lo", "hi", "bad"), [(0, 2, 0), (0, 2, 1), (10, 110, 73), (5, 6, 5)])
def test_the_run_that_ends_its_worker_is_found_by_bisection(lo, hi, bad):
    from unicyclist.studies.campaign.cluster import _culprit

    client = _Client({bad})
    assert _culprit(client, {}, lo, hi, wait=1.0) == bad
    assert len(client.tried) <= 2 * max(1, (hi - lo - 1).bit_length())


def test_a_crash_that_needs_the_runs_together_names_no_run():
    from unicyclist.studies.campaign.cluster import _culprit

    class Together(_Client):
        def submit(self, fn, config, lo, hi, pure=False):
            self.tried.append((lo, hi))
            return _Fut(lo == 0 and hi == 4)

    assert _culprit(Together(set()), {}, 0, 4, wait=1.0) is None
