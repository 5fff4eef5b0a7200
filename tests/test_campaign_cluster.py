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
                Client(stranger, timeout=3)
