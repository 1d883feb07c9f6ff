"""Reply peers of a UDP link: first come, first served while they keep talking."""

from __future__ import annotations

import pytest

from vfc.mavlink import links
from vfc.mavlink.links import MAX_PEERS, PEER_TIMEOUT_S, UdpLink


class FakeClock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


@pytest.fixture
def clock(monkeypatch: pytest.MonkeyPatch) -> FakeClock:
    c = FakeClock()
    monkeypatch.setattr(links.time, "monotonic", c)
    return c


def test_a_flood_of_new_talkers_cannot_push_out_an_active_ground_station(clock: FakeClock) -> None:
    link = UdpLink("udpin:127.0.0.1:0", "udpin", "127.0.0.1", 0)
    gcs = ("127.0.0.1", 14550)
    link._heard(gcs)
    for i in range(100):  # many senders of valid frames, while the GCS keeps talking
        clock.t += 0.01
        link._heard(("127.0.0.1", 20000 + i))
        if i % 10 == 0:
            link._heard(gcs)
    assert gcs in link.peers and len(link.peers) == MAX_PEERS


def test_a_silent_peer_frees_its_slot_for_a_new_one(clock: FakeClock) -> None:
    link = UdpLink("udpin:127.0.0.1:0", "udpin", "127.0.0.1", 0)
    first = [("127.0.0.1", 30000 + i) for i in range(MAX_PEERS)]
    for p in first:
        link._heard(p)
    newcomer = ("127.0.0.1", 40000)
    link._heard(newcomer)
    assert newcomer not in link.peers  # all slots held by talkers still alive
    clock.t += PEER_TIMEOUT_S + 0.1
    link._heard(first[0])  # one of them is still talking, the others went silent
    link._heard(newcomer)
    assert newcomer in link.peers and first[0] in link.peers


def test_udpout_replies_to_whoever_talks_instead_of_the_configured_address(clock: FakeClock) -> None:
    link = UdpLink("udpout:127.0.0.1:14550", "udpout", "127.0.0.1", 14550)
    link.open()
    try:
        assert link.peers == [("127.0.0.1", 14550)]
        talker = ("127.0.0.1", 45678)
        link._heard(talker)
        assert link.peers == [talker]
    finally:
        link.close()
