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
The recorder's parameters: one spec each, next to the config they build (no rclpy).

``recorder_parameters(resolve)`` is what the ``recorder`` node declares (docs/recording.md
shows its ``markdown_table()``); the node passes its ``resolve_topic_name`` so that topic
names are checked as the node will use them (namespace, ``~``, substitutions, remapping).
``RECORDER_PARAMETERS`` resolves relative names in the root namespace (docs, config checks).
"""
from __future__ import annotations

import datetime
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import yaml

from visionpf_ros import topics
from visionpf_ros.core.parameters import ParameterError, ParameterSet, ParamSpec, spec_defaults

from .bag_writer import BagWriter
from .image_compression import IMAGE_FORMATS, JPEG_QUALITY
from .provenance import default_run_metadata
from .storage import COMPRESSIONS, MIN_CHUNK_SIZE

DEFAULT_EXCLUDE = ("/rosout", "/parameter_events")
TOPIC_LISTS = ("topics", "exclude_topics")
RESYNC_PARAMETERS = frozenset({"topics", "all_topics", "exclude_topics"})  # change: re-plan
MAX_TOPIC_LENGTH = 255 - 8  # rmw's limit for a fully qualified topic name
_FULL_TOPIC = re.compile(r"(/[A-Za-z_][A-Za-z0-9_]*)+")


def full_topic_name_problem(name: str) -> str:
    """'' if ``name`` is a valid fully qualified ROS 2 topic name, else why not."""
    if len(name) > MAX_TOPIC_LENGTH:
        return f"longer than {MAX_TOPIC_LENGTH} characters"
    if not _FULL_TOPIC.fullmatch(name):
        return ("must be '/'-separated tokens of letters, digits and '_', each not starting "
                "with a digit")
    return ""


def default_bag_dir() -> str:
    """``bags/visionpf_<date>_<time>`` under the working directory."""
    stamp = datetime.datetime.now().strftime("%Y%m%d_%H%M%S")
    return str(Path("bags") / f"visionpf_{stamp}")


def _names_a_file(value: str) -> bool:
    return bool(value) and "\n" not in value and value.endswith((".yaml", ".yml"))


def _run_parameters(value: str) -> tuple[str, str]:
    """(YAML text, absolute file path or '') from ``run_metadata_yaml``: the text, or a file."""
    if value and "\n" not in value and Path(value).is_file():
        return Path(value).read_text(encoding="utf-8"), str(Path(value).resolve())
    return value, ""


SPECS = (
    ParamSpec("bag_dir", "", "output bag directory (NAME_0.mcap and metadata.yaml in it); "
              "'' = bags/visionpf_DATE_TIME under the working directory", read_only=True),
    ParamSpec("overwrite", False, "replace a bag already in bag_dir instead of refusing",
              read_only=True),
    ParamSpec("topics", list(topics.RECORDED), "topics to record (relative names resolve in "
              "the node's namespace); the package's topics are subscribed at once, others "
              "once the graph shows their type", type="string_array"),
    ParamSpec("all_topics", False, "also record every topic seen in the graph (polled), "
              "except exclude_topics and hidden (/_...) topics"),
    ParamSpec("exclude_topics", list(DEFAULT_EXCLUDE), "topics never recorded with all_topics",
              type="string_array"),
    ParamSpec("discovery_period", 1.0, "wall time between graph polls", "s", 0.05, 60.0),
    ParamSpec("compression", "zstd", "MCAP chunk compression", choices=tuple(COMPRESSIONS),
              read_only=True),
    ParamSpec("chunk_size", 1 << 20, "uncompressed bytes per MCAP chunk; a SIGKILL loses at "
              "most one chunk", "B", MIN_CHUNK_SIZE, 1 << 30, read_only=True),
    ParamSpec("flush_period", 1.0, "longest wall time a message waits in an open chunk before "
              "it is written out (bounds the loss on SIGKILL)", "s", 0.01, 600.0),
    ParamSpec("qos_depth", 1000, "subscription history depth (KEEP_LAST): messages DDS buffers "
              "while the executor is busy; applies to subscriptions created from then on",
              "messages", 1, 1_000_000),
    ParamSpec("run_metadata_yaml", "", "parameter YAML of the run stored in the bag's "
              "visionpf_ros.run metadata: the text, or a path to the file", read_only=True),
    ParamSpec("seed", -1, "random seed of the run for the metadata; -1 = unknown", "", -1, 2**62,
              read_only=True),
    ParamSpec("fsync", False, "fsync after every chunk (survives power loss, slower)",
              read_only=True),
    ParamSpec("image_format", "png", "how sensor_msgs/Image topics T are stored: as "
              "sensor_msgs/CompressedImage under T/compressed (png: lossless, jpeg: "
              "jpeg_quality), compressed on the writer thread; raw: as they came, under T",
              choices=IMAGE_FORMATS, read_only=True),
    ParamSpec("jpeg_quality", JPEG_QUALITY, "JPEG quality of image_format jpeg", "", 1, 100,
              read_only=True),
    ParamSpec("max_queue_mb", 128, "bound of the queue between the callbacks and the writer "
              "thread; messages that do not fit are dropped and counted", "MiB", 1, 1 << 16),
)


@dataclass(frozen=True)
@spec_defaults(ParameterSet(SPECS, dict))
class RecorderConfig:
    """What the recorder node records, where, and how it writes the bag: SPECS."""

    bag_dir: str
    overwrite: bool
    topics: tuple[str, ...]
    all_topics: bool
    exclude_topics: tuple[str, ...]
    discovery_period: float
    compression: str
    chunk_size: int
    flush_period: float
    qos_depth: int
    run_metadata_yaml: str
    seed: int
    fsync: bool
    image_format: str
    jpeg_quality: int
    max_queue_mb: int

    def __post_init__(self) -> None:
        for spec in SPECS:  # the specs' types and ranges, also when built without them
            spec.check(list(getattr(self, spec.name)) if spec.name in TOPIC_LISTS
                       else getattr(self, spec.name))
        if self.bag_dir and Path(self.bag_dir).exists() and not Path(self.bag_dir).is_dir():
            raise ValueError(f"bag_dir {self.bag_dir!r} exists and is not a directory")
        if _names_a_file(self.run_metadata_yaml) and not Path(self.run_metadata_yaml).is_file():
            raise ValueError("run_metadata_yaml names a file that does not exist: "
                             f"{self.run_metadata_yaml!r}")


def recorder_parameters(resolve: Callable[[str], str] = topics.absolute
                        ) -> ParameterSet[RecorderConfig]:
    """Build the recorder's ParameterSet; ``resolve`` turns a topic parameter into a full name."""
    def build(values: Mapping[str, Any]) -> RecorderConfig:
        for name in TOPIC_LISTS:
            for topic in values[name]:
                if not topic:
                    continue  # an empty entry is ignored
                try:
                    problem = full_topic_name_problem(resolve(topic))
                except Exception as exc:  # noqa: BLE001 - rclpy raises several types
                    problem = str(exc)
                if problem:
                    raise ParameterError(name, f"invalid topic name {topic!r}: {problem}")
        return RecorderConfig(**{k: tuple(v) if k in TOPIC_LISTS else v
                                 for k, v in values.items()})

    return ParameterSet(SPECS, build)


RECORDER_PARAMETERS = recorder_parameters()


def open_bag(config: RecorderConfig, values: Mapping[str, Any], node_name: str,
             **writer_options: Any) -> BagWriter:
    """
    Open the BagWriter for ``config``, with the run metadata.

    The metadata holds the run's parameter YAML, the seed and the recorder's own parameter
    ``values``; seed, git revision and version also go to metadata.yaml's custom_data.
    ``writer_options`` go to BagWriter as they are (e.g. ``on_warning``).
    """
    parameters_yaml, params_file = _run_parameters(config.run_metadata_yaml)
    extra = {"recorder_parameters": yaml.safe_dump(
        {node_name: {"ros__parameters": dict(values)}}, sort_keys=True)}
    if params_file:
        extra["parameters_file"] = params_file
    meta = default_run_metadata(parameters_yaml, None if config.seed < 0 else config.seed, extra)
    writer = BagWriter(config.bag_dir or default_bag_dir(), compression=config.compression,
                       chunk_size=config.chunk_size, flush_period=config.flush_period,
                       overwrite=config.overwrite, metadata=meta, fsync=config.fsync,
                       max_queue_bytes=config.max_queue_mb << 20, **writer_options)
    writer.custom_data.update({f"visionpf_ros.{key}": meta[key]
                               for key in ("git_revision", "seed", "package_version")})
    return writer
