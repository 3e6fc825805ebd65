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
