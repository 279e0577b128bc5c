# Copyright 2026 visionpf_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Which topics the recorder subscribes, and with which QoS: pure functions of graph data.

Plain data in (resolved topic names, the graph's topic -> types, each publisher's offered QoS
as the mapping rosbag2 stores, see ``qos_dict``), plain data out; the node
(``visionpf_ros.nodes.recorder``) queries the graph and creates the subscriptions. The QoS
rules are those of ``ros2 bag record``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Collection, Mapping, Sequence

from visionpf_ros import topics

from .bag_metadata import qos_dict
from .msgdefs import full_type_name

RELIABLE, BEST_EFFORT = "reliable", "best_effort"
VOLATILE, TRANSIENT_LOCAL = "volatile", "transient_local"

# What sync_steps asks the node to do, in order.
DROP = "drop"                # destroy the subscription (no longer wanted)
WAIT = "wait"                # wanted, type still unknown
MIXED_TYPES = "mixed_types"  # the graph shows several types: only `type_name` is recorded
SUBSCRIBE = "subscribe"
RESUBSCRIBE = "resubscribe"  # replace a reliable subscription that matches no publisher
REPLACING = (DROP, SUBSCRIBE, RESUBSCRIBE)  # steps that end the topic's current subscription

OfferedQos = Mapping[str, Any]  # one publisher's QoS, keys as in qos_dict


@dataclass(frozen=True)
class Subscribed:
    """A subscription the recorder holds."""

    type_name: str
    reliability: str


@dataclass(frozen=True)
class Step:
    """One thing to do for one topic; QoS fields are set for SUBSCRIBE and RESUBSCRIBE."""

    action: str
    topic: str
    type_name: str = ""
    reliability: str = ""
    durability: str = ""
    graph_types: tuple[str, ...] = ()


def _policy_name(value: Any) -> str:
    return str(getattr(value, "name", value)).lower()


def offered_qos(profile: Any) -> dict[str, Any]:
    """Return a publisher's QoS (an rclpy QoSProfile) as plain values, as rosbag2 stores it."""
    return qos_dict(
        history=_policy_name(profile.history), depth=profile.depth,
        reliability=_policy_name(profile.reliability),
        durability=_policy_name(profile.durability), deadline_ns=profile.deadline.nanoseconds,
        lifespan_ns=profile.lifespan.nanoseconds, liveliness=_policy_name(profile.liveliness),
        liveliness_lease_duration_ns=profile.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions)


def describe(step: Step) -> str:
    """Return the log line of a DROP, WAIT or MIXED_TYPES step."""
    if step.action == DROP:
        return f"stopped recording {step.topic}"
    if step.action == WAIT:
        return f"waiting for {step.topic} to appear (type unknown)"
    return f"{step.topic} has types {list(step.graph_types)}; recording {step.type_name} only"


def is_hidden(topic: str) -> bool:
    """Hidden topics (a token starting with '_') are not recorded by ``all_topics``."""
    return any(part.startswith("_") for part in topic.split("/") if part)


def wanted_topics(requested: Sequence[str], known_types: Mapping[str, str],
                  graph: Mapping[str, Sequence[str]], all_topics: bool = False,
                  exclude: Collection[str] = ()) -> dict[str, str | None]:
    """
    Topic -> type name (None while unknown), in recording order.

    ``requested``: the resolved ``topics`` ('' entries are skipped); the graph's type wins
    over ``known_types`` (the package's own topics). With ``all_topics`` every typed, visible
    graph topic not in ``exclude`` is added.
    """
    wanted: dict[str, str | None] = {}
    for topic in requested:
        if topic:
            types = graph.get(topic)
            wanted[topic] = types[0] if types else known_types.get(topic)
    if all_topics:
        for topic, types in graph.items():
            if types and topic not in wanted and topic not in exclude and not is_hidden(topic):
                wanted[topic] = types[0]
    return wanted


def subscription_qos(offered: Sequence[OfferedQos]) -> tuple[str, str]:
    """(reliability, durability): best effort if any publisher is, transient local if all are."""
    reliability = BEST_EFFORT if any(q["reliability"] == BEST_EFFORT for q in offered) \
        else RELIABLE
    durability = TRANSIENT_LOCAL if offered and all(
        q["durability"] == TRANSIENT_LOCAL for q in offered) else VOLATILE
    return reliability, durability


def sync_steps(wanted: Mapping[str, str | None], subscribed: Mapping[str, Subscribed],
               graph: Mapping[str, Sequence[str]],
               offered: Mapping[str, Sequence[OfferedQos]]) -> list[Step]:
    """
    Decide what to do to record ``wanted`` given the current subscriptions and the graph.

    ``offered``: the publishers' QoS per topic (missing = no publisher). A reliable
    subscription never matches best-effort publishers: it is re-created once every publisher
    is best effort.
    """
    steps = [Step(DROP, topic) for topic in subscribed if topic not in wanted]
    for topic, type_name in wanted.items():
        if type_name is None:
            steps.append(Step(WAIT, topic))
            continue
        current = subscribed.get(topic)
        recorded = current.type_name if current else full_type_name(type_name)
        graph_types = tuple(full_type_name(t) for t in graph.get(topic, ()))
        if len(set(graph_types)) > 1 or (current and graph_types and recorded not in graph_types):
            steps.append(Step(MIXED_TYPES, topic, recorded, graph_types=graph_types))
        publishers = offered.get(topic, ())
        if current is None:
            steps.append(Step(SUBSCRIBE, topic, recorded, *subscription_qos(publishers)))
        elif current.reliability == RELIABLE and publishers and all(
                q["reliability"] == BEST_EFFORT for q in publishers):
            steps.append(Step(RESUBSCRIBE, topic, recorded, *subscription_qos(publishers)))
    return steps


def plan(config: Any, resolve: Callable[[str], str], graph: Mapping[str, Sequence[str]],
         subscribed: Mapping[str, Subscribed],
         offered: Callable[[str], Sequence[OfferedQos]]) -> list[Step]:
    """
    ``sync_steps`` for the topics a ``RecorderConfig`` wants.

    ``resolve`` makes a topic parameter a full name (the node's); ``offered(topic)`` asks the
    graph for the publishers' QoS.
    """
    known_types = {resolve(t): type_name for t, type_name in topics.RECORDED.items()}
    wanted = wanted_topics([resolve(t) for t in config.topics if t], known_types, graph,
                           config.all_topics, {resolve(t) for t in config.exclude_topics if t})
    return sync_steps(wanted, subscribed, graph,
                      {t: offered(t) for t, type_name in wanted.items() if type_name})


def unmatched(names: Sequence[str], publishers: Mapping[str, int],
              with_subscribed: bool = False) -> list[str]:
    """
    ``names`` without a subscription that matched a publisher.

    ``publishers``: subscribed topic -> publishers matched; ``with_subscribed`` also checks the
    subscribed topics not in ``names`` (those ``all_topics`` added).
    """
    names = list(names)
    if with_subscribed:
        names += [t for t in publishers if t not in names]
    return [n for n in names if not publishers.get(n)]
