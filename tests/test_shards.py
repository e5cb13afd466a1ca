"""The test-suite sharder (tests/shards.py): files dealt by measured seconds, the fixed-port files kept together."""

import shards


def test_files_are_dealt_largest_first_to_the_least_loaded_process():
    seconds = {"test_a.py": 100.0, "test_b.py": 60.0, "test_c.py": 50.0, "test_d.py": 10.0}
    dealt = shards.deal(sorted(seconds), seconds, 2)
    loads = sorted(sum(seconds[f] for f in d) for d in dealt)
    assert loads == [110.0, 110.0]
    assert sorted(f for d in dealt for f in d) == sorted(seconds)


def test_fixed_port_files_stay_in_one_process_and_unknown_files_get_the_default():
    files = ["test_x.py", *shards.TOGETHER, "test_y.py"]
    dealt = shards.deal(files, {}, 3)
    holding = [d for d in dealt if set(shards.TOGETHER) & set(d)]
    assert len(holding) == 1 and set(shards.TOGETHER) <= set(holding[0])
    assert len(dealt) == 3 and sorted(f for d in dealt for f in d) == sorted(files)


def test_more_shards_than_files_drops_the_empty_ones():
    assert shards.deal(["test_a.py"], {"test_a.py": 1.0}, 4) == [["test_a.py"]]


def test_per_file_seconds_are_summed_from_the_durations_section(tmp_path):
    log = tmp_path / "shard-0.log"
    log.write_text("12.50s call     tests/test_a.py::test_one\n 0.50s setup    tests/test_a.py::test_one\n"
                   "3.00s call     tests/test_b.py::test_two[x-1]\nnot a duration line\n")
    assert shards.file_seconds([log]) == {"test_a.py": 13.0, "test_b.py": 3.0}
