"""Compile flags: the $SYMOSC_OPT override and the cache key of CPU-tuned builds."""

from __future__ import annotations

from symosc.codegen.build import BUILD_FLAGS, LARGE_SOURCE_BYTES, default_flags, machine_key, tuning_flags


def test_default_flags_pick_the_level_by_source_size(monkeypatch):
    monkeypatch.delenv("SYMOSC_OPT", raising=False)
    assert default_flags(1000) == BUILD_FLAGS
    assert default_flags(LARGE_SOURCE_BYTES + 1)[0] == "-Os"
    assert tuning_flags() == []


def test_symosc_opt_is_split_into_flags_and_feeds_the_baseline(monkeypatch):
    monkeypatch.setenv("SYMOSC_OPT", "-O2  -march=native -fno-plt")
    flags = default_flags(1000)
    assert flags == ("-O2", "-march=native", "-fno-plt", *BUILD_FLAGS[1:])
    assert tuning_flags() == ["-march=native", "-fno-plt"]  # the C++ baseline gets these, not -O2
    assert default_flags(1000, environment=False) == BUILD_FLAGS  # what meta.json records


def test_builds_that_choose_the_instruction_set_are_cached_per_cpu():
    # -mavx2 (the same bits as the portable build, docs/benchmarks.md) or -march=x86-64-v3
    # libraries must not be handed to a CPU without AVX2 through a shared cache.
    assert machine_key(BUILD_FLAGS) == b""
    assert machine_key(("-O3", "-fno-plt")) == b""
    key = machine_key(("-O3", "-march=native"))
    assert key and key != machine_key(("-O3",))
    for flags in (("-O3", "-mavx2"), ("-Os", "-march=x86-64-v3"), ("-O3", "-mcpu=native"), ("-O2", "-mfma")):
        assert machine_key(flags) == key
