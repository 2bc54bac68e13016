"""Seeded delays and losses of the in-process mode's links (hawkeye_tools.links)."""

from __future__ import annotations

import numpy as np
import pytest

from hawkeye_tools.links import Links, parse_delay, parse_loss


def test_specs_name_topics_and_nodes_and_what_they_do() -> None:
    d = parse_delay("/usv_*/pose>/usv_*/controller=100~25")
    assert (d.where.topics, d.where.nodes, d.delay_s, d.jitter_s) == ("/usv_*/pose", "/usv_*/controller", 0.1, 0.025)
    assert d.where.matches("/usv_3/pose", "/usv_3/controller") and not d.where.matches("/usv_3/pose", "/planner")
    x = parse_loss("/usv_*/reference=30")
    assert (x.where.nodes, x.probability) == ("*", pytest.approx(0.3))
    assert Links((d,), (x,), 4).describe() == {"delays_ms": {"/usv_*/pose>/usv_*/controller": [100.0, 25.0]},
                                                "losses_percent": {"/usv_*/reference": 30.0}, "seed": 4}


@pytest.mark.parametrize("spec,message", [("usv_1/pose=50", "begin with '/'"), ("/usv_1/pose", "TOPICS"),
                                          ("/a>=5", "TOPICS"), ("/a=50~60", "JITTER_MS <= MS"),
                                          ("/a=900~200", "<= 1000"), ("/a=fast", "numbers")])
def test_a_bad_delay_spec_says_what_is_wrong(spec: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parse_delay(spec)


@pytest.mark.parametrize("spec", ["/a=95", "/a=-1", "/a=lots"])
def test_a_bad_loss_spec_says_what_is_wrong(spec: str) -> None:
    with pytest.raises(ValueError, match="PERCENT"):
        parse_loss(spec)


def test_each_link_draws_its_own_stream_from_the_seed() -> None:
    def draws(seed: int, *others: str) -> list[int | None]:
        links = Links.parse(["/t=100~25"], ["/t=30"], seed=seed)
        for other in others:  # another pair's draws change nothing of this one's
            links.link("/t", other).delivery_ns()
        link = links.link("/t", "/n")
        return [link.delivery_ns() for _ in range(2000)]

    first = draws(7)
    assert first == draws(7, "/other") and first != draws(8)
    lost = sum(d is None for d in first)
    assert 0.26 < lost / len(first) < 0.34
    delays = np.array([d for d in first if d is not None]) * 1e-9
    assert delays.min() >= 0.075 and delays.max() <= 0.125 and abs(delays.mean() - 0.1) < 0.003


def test_a_link_no_spec_matches_delivers_at_once() -> None:
    links = Links.parse(["/usv_*/pose>/usv_*/controller=50"], [])
    assert links.link("/usv_1/pose", "/planner").delivery_ns() == 0
    assert links.link("/usv_1/pose", "/usv_1/controller").delivery_ns() == 50_000_000
