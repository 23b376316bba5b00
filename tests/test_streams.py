"""The seed-stream tags (anticipate.sim.streams): one table, distinct tags in each namespace,
and the values every stored run was made with."""

from __future__ import annotations

import ast
from pathlib import Path

from anticipate.sim import streams

SRC = Path(__file__).resolve().parents[1] / "src" / "anticipate"


def test_tags_are_distinct_in_each_namespace():
    for table in (streams.LIFE_KEY_TAGS, streams.OPTIMIZER_TAGS, streams.OPTIMIZER_SUB_TAGS):
        assert len(set(table.values())) == len(table), table


def test_the_tables_list_every_tag():
    """Every upper-case integer of the module is in one namespace table (ES_STREAM, the
    namespace's own tag, aside): a new tag cannot be left out of the distinctness check."""
    listed = {**streams.LIFE_KEY_TAGS, **streams.OPTIMIZER_TAGS, **streams.OPTIMIZER_SUB_TAGS}
    ints = {k for k, v in vars(streams).items() if k.isupper() and isinstance(v, int)}
    assert ints - {"ES_STREAM"} == set(listed)
    assert all(getattr(streams, k) == v for k, v in listed.items())


def test_values_are_those_of_the_stored_runs():
    """Changing a tag changes every result: these values are part of a run's identity."""
    assert streams.LIFE_KEY_TAGS == {"STARTS": 1, "NOISE": 2, "REEVAL_STARTS": 3,
                                     "REEVAL_NOISE": 4, "LONG_STARTS": 5, "LONG_NOISE": 6,
                                     "TRAJECTORY_STARTS": 7}
    assert (streams.ES_STREAM, streams.ES_INIT, streams.ES_VARIATION, streams.CMAES_STREAM,
            streams.OPENAI_ES_STREAM) == (0x4553, 0, 1, 2, 3)
    assert (streams.OPTIMIZER_INIT, streams.OPTIMIZER_SAMPLE) == (0, 1)


def test_no_other_module_defines_a_stream_tag():
    """The tags are defined in sim/streams.py only: no module assigns a name of the table."""
    names = {*streams.LIFE_KEY_TAGS, *streams.OPTIMIZER_TAGS, *streams.OPTIMIZER_SUB_TAGS,
             "ES_STREAM"}
    for path in SRC.rglob("*.py"):
        if path.name == "streams.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Assign):
                for t in node.targets:
                    for n in ast.walk(t):
                        assert not (isinstance(n, ast.Name) and n.id in names), \
                            f"{path}:{node.lineno} assigns the stream tag {n.id}"
