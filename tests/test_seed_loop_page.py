"""examples/seed_loop_page.py's swap table: each cell from fall_causes.json as it says, the
noise draws beside the swaps that were run on them, and the command that wrote them."""

import json
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "examples"))
import seed_loop_page  # noqa: E402


def test_the_causes_table_shows_falls_stands_and_draws(tmp_path):
    rows = [{"point": "torso front", "impulse_ns": 9.5, "swaps": {
        "seed loop": {"fell": True, "fall_time_s": 3.97, "com_excursion_m": 0.41},
        "joint velocities true": {"fell": False, "fall_time_s": None,
                                  "com_excursion_m": 0.1534,
                                  "draws": {"stood": 8, "of": 8}},
        "delay 0": {"fell": False, "fall_time_s": None, "com_excursion_m": 0.139,
                    "draws": {"stood": 3, "of": 8}},
        "noise off": {"error": "boom"}}}]
    (tmp_path / "fall_causes.json").write_text(json.dumps(rows))
    lines = seed_loop_page.causes_section(tmp_path, "docs/results")
    table = [line for line in lines if line.startswith("| torso front")]
    assert table == ["| torso front 9.5 Ns | **fall** 3.97 s | stands, 153.40 mm; on 8 of 8 more "
                     "draws | stands, 139.00 mm; on 3 of 8 more draws | raised |"]
    assert lines[2] == "| push | seed loop | joint velocities true | delay 0 | noise off |"
    assert any("--draws 8`" in line for line in lines)


def test_without_draws_the_command_has_none(tmp_path):
    rows = [{"point": "torso back, high", "impulse_ns": 9.5, "swaps": {
        "seed loop": {"fell": False, "fall_time_s": None, "com_excursion_m": 0.0624}}}]
    (tmp_path / "fall_causes.json").write_text(json.dumps(rows))
    lines = seed_loop_page.causes_section(tmp_path, "docs/results")
    assert "| torso back, high 9.5 Ns | stands, 62.40 mm |" in lines
    assert not any("draws" in line for line in lines)


def test_a_table_without_falls_says_so_not_an_older_tables_swaps(tmp_path, monkeypatch):
    """fall_causes.py on a push table with no fall writes an empty list over the last table's
    swaps, and the page then says there is none to swap (no table)."""
    import fall_causes   # beside the page's module
    table = tmp_path / "push_table_seed.json"
    table.write_text(json.dumps({"pd": [{"point": "torso front", "impulse_ns": 9.5,
                                         "fell": False}]}))
    (tmp_path / "fall_causes.json").write_text(json.dumps(
        [{"point": "torso front", "impulse_ns": 9.5, "swaps": {"seed loop": {"fell": True}}}]))
    monkeypatch.setattr(sys, "argv", ["fall_causes.py", "--table", str(table),
                                      "--out", str(tmp_path)])
    fall_causes.main()
    assert json.loads((tmp_path / "fall_causes.json").read_text()) == []
    lines = seed_loop_page.causes_section(tmp_path, "docs/results")
    assert any("has no fall: no swap to run" in line for line in lines)
    assert not any(line.startswith("| push |") for line in lines)
