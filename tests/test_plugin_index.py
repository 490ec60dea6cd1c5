"""The remembered list of installed plugins: the same as reading the distributions, renewed when
a package is installed or removed, never a failure when its file is bad or cannot be written."""

from __future__ import annotations

import importlib
import json
import os
import sys

import pytest
from test_mission_plugins import make_distribution

from arborist.mission import ENTRY_POINT_GROUP, builtin_registry, plugin_index


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A cache folder of the test's own (XDG_CACHE_HOME), the cache on."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv(plugin_index.CACHE_ENV, raising=False)
    return tmp_path / "cache" / "arborist" / f"entry-points-{ENTRY_POINT_GROUP}.json"


def test_the_remembered_list_is_what_reading_the_distributions_gives(cache):
    read = plugin_index.scan(ENTRY_POINT_GROUP)
    assert ("skill_detect", "arborist.plugins.detect") in read
    assert plugin_index.entry_points(ENTRY_POINT_GROUP) == read  # first start: read, written
    assert remembered(cache) == [[list(p) for p in read]]
    assert plugin_index.entry_points(ENTRY_POINT_GROUP) == read  # then: from the file


def test_a_package_installed_since_the_last_start_is_found(cache, tmp_path, monkeypatch):
    site = tmp_path / "site"
    site.mkdir()
    monkeypatch.syspath_prepend(str(site))
    before = plugin_index.entry_points(ENTRY_POINT_GROUP)
    assert not any(name == "shout" for name, _ in before)
    stamp = os.stat(site).st_mtime_ns
    make_distribution(site)  # as pip does: a new *.dist-info folder in a sys.path folder
    os.utime(site, ns=(stamp + 10**9, stamp + 10**9))  # the folder's time moves on
    importlib.invalidate_caches()
    after = plugin_index.entry_points(ENTRY_POINT_GROUP)
    assert ("shout", "shoutplug") in after
    registry = builtin_registry()
    registry.load_entry_points(cached=True)
    assert registry.problems == [] and registry.get("shout") is not None


@pytest.mark.parametrize(
    "text",
    [
        "",
        "{not json",
        "[]",
        '{"key": 1}',
        json.dumps({"key": None, "entry_points": 5}),  # the first format's shape
        json.dumps({"format": plugin_index.FORMAT, "lists": {"key": "x"}}),
        json.dumps({"format": plugin_index.FORMAT, "lists": [5, {"key": 1, "entry_points": []}]}),
    ],
)
def test_a_bad_cache_file_is_read_past_and_written_anew(cache, text):
    cache.parent.mkdir(parents=True)
    cache.write_text(text)
    read = plugin_index.scan(ENTRY_POINT_GROUP)
    assert plugin_index.entry_points(ENTRY_POINT_GROUP) == read
    assert remembered(cache) == [[list(p) for p in read]]


def test_a_forged_list_under_the_right_key_is_refused_if_it_is_not_name_value_pairs(cache):
    plugin_index.entry_points(ENTRY_POINT_GROUP)
    data = json.loads(cache.read_text())
    data["lists"][0]["entry_points"] = [["only-a-name"], [1, 2]]
    cache.write_text(json.dumps(data))
    assert plugin_index.entry_points(ENTRY_POINT_GROUP) == plugin_index.scan(ENTRY_POINT_GROUP)


def remembered(cache):
    """The lists the cache file holds, newest first."""
    return [entry["entry_points"] for entry in json.loads(cache.read_text())["lists"]]


def test_two_ways_of_starting_that_alternate_each_find_their_list_remembered(cache, monkeypatch):
    # `arborist` and `python -m arborist` see different sys.path[0]s: different keys
    scans = []
    real_scan = plugin_index.scan
    monkeypatch.setattr(plugin_index, "scan", lambda group: scans.append(group) or real_scan(group))
    monkeypatch.setattr(sys, "path", ["/usr/bin", *sys.path])
    lists = {}
    for start in ("/usr/bin", str(cache.parent.parent)) * 3:
        sys.path[0] = start
        lists.setdefault(start, plugin_index.entry_points(ENTRY_POINT_GROUP))
        assert plugin_index.entry_points(ENTRY_POINT_GROUP) == lists[start]
    assert len(scans) == 2  # once per key, never again
    assert len(remembered(cache)) == 2


def test_the_cache_keeps_the_newest_few_keys(cache, tmp_path, monkeypatch):
    for n in range(plugin_index.KEPT_KEYS + 3):
        folder = tmp_path / f"site-{n}"
        folder.mkdir()
        monkeypatch.syspath_prepend(str(folder))
        plugin_index.entry_points(ENTRY_POINT_GROUP)
    keys = [entry["key"] for entry in json.loads(cache.read_text())["lists"]]
    assert len(keys) == plugin_index.KEPT_KEYS
    assert keys[0] == plugin_index.installed_key()  # the newest first


def test_a_cache_that_cannot_be_written_is_not_an_error(tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    monkeypatch.delenv(plugin_index.CACHE_ENV, raising=False)
    assert plugin_index.entry_points(ENTRY_POINT_GROUP) == plugin_index.scan(ENTRY_POINT_GROUP)


def test_the_cache_can_be_turned_off(cache, monkeypatch):
    monkeypatch.setenv(plugin_index.CACHE_ENV, "off")
    assert plugin_index.entry_points(ENTRY_POINT_GROUP) == plugin_index.scan(ENTRY_POINT_GROUP)
    assert not cache.exists()


def test_an_entry_point_value_names_a_module_or_an_attribute_in_it():
    assert plugin_index.load("arborist.plugins.detect").__name__ == "arborist.plugins.detect"
    assert plugin_index.load("os.path:join") is os.path.join
    assert plugin_index.load("os:path.join [extra]") is os.path.join
    with pytest.raises(ModuleNotFoundError):
        plugin_index.load("no_such_module_here:thing")


def test_a_fifo_or_a_folder_where_the_cache_file_should_be_is_read_past_not_waited_on(cache):
    cache.parent.mkdir(parents=True)
    os.mkfifo(cache)  # nobody will ever write to it: reading it would wait for ever
    assert plugin_index.entry_points(ENTRY_POINT_GROUP) == plugin_index.scan(ENTRY_POINT_GROUP)
    cache.unlink()
    cache.mkdir()
    assert plugin_index.entry_points(ENTRY_POINT_GROUP) == plugin_index.scan(ENTRY_POINT_GROUP)
