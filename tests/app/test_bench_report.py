"""The benchmark page is the JSON's figures, laid out as tables."""

from app.bench.report import benchmarks_markdown, write_benchmarks_markdown

RESULTS = {
    "model": {"muscles": 31, "ms_per_frame": {"15": 2.1159, "40": 5.625}},
    "reconstruct": {
        "muscles": {
            "biceps": {"default": {"seconds": 0.57, "closed": True}, "ratio": 0.36},
            "deltoid": {"default": {"seconds": 0.15, "closed": False}, "ratio": 0.38},
        },
        "table": ["biceps 0.57 s", "deltoid 0.15 s", "a", "b"],
    },
    "outline": {"phantom_dice": [{"name": "biceps", "dice_mean": 0.99331}, {"name": "deltoid", "dice_mean": 0.9726}]},
}


def test_scalars_members_and_lists_become_tables():
    page = benchmarks_markdown(RESULTS)
    lines = page.splitlines()
    assert lines[0] == "# Benchmark figures"
    assert "| muscles | 31 |" in lines
    assert "| 40 | 5.625 |" in lines
    assert "|  | ratio |" in lines and "| biceps | 0.36 |" in lines
    assert "#### reconstruct: muscles: default" in lines
    assert "| biceps | 0.57 | true |" in lines and "| deltoid | 0.15 | false |" in lines
    assert "| name | dice_mean |" in lines and "| biceps | 0.9933 |" in lines
    block = lines.index("### reconstruct: table")
    assert lines[block + 2 : block + 5] == ["```", "biceps 0.57 s", "deltoid 0.15 s"]


def test_page_is_written_whole(tmp_path):
    path = write_benchmarks_markdown(RESULTS, tmp_path / "benchmarks.md", command="make bench")
    written = path.read_text(encoding="utf-8").splitlines()
    expected = benchmarks_markdown(RESULTS).splitlines()
    assert written[2].startswith("Written by `make bench` on ")
    assert written[:2] + written[3:] == expected[:2] + expected[3:]


def test_rows_spread_their_objects_over_columns_in_order():
    results = {
        "fidelity": {
            "muscles": [
                {"name": "a", "rest_pct": 0.2, "default": {"stretch": 1e-13, "flex": 2e-13}, "ms": 3.0},
                {"name": "b", "rest_pct": -0.6, "tendon_mm3": 812.5, "default": {"stretch": 0.25}, "ms": 4.0},
            ],
            "misses": [],
            "warnings": [
                "a, flex: frame 12 (t = 0.37 s): a: slices 9 and 10 cross inside the muscle: the bend is tight"
            ],
        }
    }
    lines = benchmarks_markdown(results).splitlines()
    assert "| name | rest_pct | tendon_mm3 | default: stretch | default: flex | ms |" in lines
    assert "| a | 0.2 |  | 1e-13 | 2e-13 | 3 |" in lines
    assert "| b | -0.6 | 812.5 | 0.25 |  | 4 |" in lines
    assert not any("{" in line for line in lines)
    assert "| misses | none |" in lines
    block = lines.index("### fidelity: warnings")
    assert lines[block + 2 : block + 5] == ["```", results["fidelity"]["warnings"][0], "```"]
