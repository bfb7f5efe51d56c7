"""The HTML report and metrics files on a synthetic mission."""

from __future__ import annotations

import base64
import csv
import hashlib
import json
import struct
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from smoother.evaluation.alignment import Alignment
from smoother.evaluation.reference import SurveyedPath
from smoother.report.content import ReportInputs, build_content, evaluate_all
from smoother.report.figures import FIGURE_WIDTH_PX
from smoother.report.html import render_report, write_report
from smoother.report.tables import METRICS_CSV, METRICS_JSON, write_metrics
from tests.report import synthetic

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


class _Collector(HTMLParser):
    """Collects images, external references and section ids of an HTML document."""

    def __init__(self) -> None:
        super().__init__()
        self.images: list[dict[str, str | None]] = []
        self.external: list[str] = []
        self.tags: list[str] = []
        self.ids: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        attributes = dict(attrs)
        self.tags.append(tag)
        if attributes.get("id"):
            self.ids.append(str(attributes["id"]))
        if tag == "img":
            self.images.append(attributes)
        for key in ("src", "href"):
            value = attributes.get(key)
            if value and not value.startswith(("data:", "#")):
                self.external.append(value)


def png_size(png: bytes) -> tuple[int, int]:
    """Width and height (px) from a PNG's IHDR chunk."""
    assert png[:8] == PNG_SIGNATURE
    width, height = struct.unpack(">II", png[16:24])
    return int(width), int(height)


def parse_report(text: str) -> _Collector:
    """Parse a report and check that every embedded image is a PNG of its stated size."""
    collector = _Collector()
    collector.feed(text)
    collector.close()
    assert collector.external == []  # self-contained: opens offline
    assert "script" not in collector.tags
    assert "link" not in collector.tags
    for image in collector.images:
        src = str(image["src"])
        assert src.startswith("data:image/png;base64,")
        png = base64.b64decode(src.split(",", 1)[1], validate=True)
        assert len(png) > 1000
        assert png_size(png) == (int(str(image["width"])), int(str(image["height"])))
    return collector


@pytest.fixture(scope="module")
def mission():
    config = synthetic.falcon_config()
    data = synthetic.sensor_data(config)
    return config, data, synthetic.estimates(data), synthetic.reference()


@pytest.fixture(scope="module")
def content(mission):
    config, data, estimates, reference = mission
    return build_content(
        estimates,
        reference=reference,
        data=data,
        config=config,
        inputs=_inputs(),
        failures={"rts-hydro": "EstimationError: no thruster topic"},
        run_times_s={"ekf-kinematic": 1.5, "isam2": 4.25},
    )


def _inputs() -> ReportInputs:
    return ReportInputs.collect(
        ["mission.bag"], None, reference="synthetic truth", command="hydronav compare mission.bag"
    )


def test_report_embeds_every_figure_at_its_size(content) -> None:
    names = [f.name for f in content.figures]
    assert names == [
        "top-view",
        "position-error",
        "surge-model-dvl",
        "yaw-rate-model-gyro",
        "water-current",
        "dvl-timeline",
        "innovations",
    ]
    for figure in content.figures:
        assert png_size(figure.png) == (figure.width_px, figure.height_px)
        assert figure.width_px == FIGURE_WIDTH_PX
        assert figure.height_px >= 300
    text = render_report(content)
    parsed = parse_report(text)
    assert len(parsed.images) == len(content.figures)
    for name in names:
        assert f"fig-{name}" in parsed.ids
    assert "rts-hydro" in text
    assert "no thruster topic" in text
    assert "Umeyama" not in text  # no alignment unless asked
    assert "4.2" in text  # run times are shown


def test_metrics_files_have_a_row_per_estimator(content, tmp_path: Path) -> None:
    write_metrics(tmp_path, content)
    document = json.loads((tmp_path / METRICS_JSON).read_text(encoding="utf-8"))
    assert document["alignment"] == "none"
    rows = {row["estimator"]: row for row in document["estimators"]}
    assert list(rows) == ["ekf-kinematic", "isam2", "rts-hydro"]
    assert rows["rts-hydro"]["status"] == "failed"
    assert rows["rts-hydro"]["error"] == "EstimationError: no thruster topic"
    assert rows["isam2"]["status"] == "ok"
    assert rows["isam2"]["rms_3d_m"] < 0.2  # 5 cm noise per axis
    assert rows["isam2"]["current_rms_m_s"] == pytest.approx(np.hypot(0.01, 0.01))
    assert rows["ekf-kinematic"]["current_rms_m_s"] is None
    assert rows["isam2"]["run_time_s"] == 4.25
    with (tmp_path / METRICS_CSV).open(encoding="utf-8") as handle:
        table = list(csv.DictReader(handle))
    assert [r["estimator"] for r in table] == ["ekf-kinematic", "isam2", "rts-hydro"]
    assert float(table[1]["rms_3d_m"]) == pytest.approx(rows["isam2"]["rms_3d_m"])


def test_aligned_metrics_say_so(mission) -> None:
    _, _, estimates, reference = mission
    evaluations, problems = evaluate_all(estimates, reference, Alignment.YAW)
    assert problems == {}
    metrics = evaluations["isam2"].metrics.as_dict()
    assert metrics["alignment"] == "yaw"
    transform = metrics["alignment_transform"]
    assert isinstance(transform, dict)
    assert abs(float(transform["yaw_deg"])) < 0.1  # nothing to rotate but noise


def test_report_without_reference_and_with_a_surveyed_path(mission, tmp_path: Path) -> None:
    config, data, estimates, _ = mission
    path = write_report(
        tmp_path, estimates, reference=None, data=data, config=config, inputs=_inputs()
    )
    assert path == tmp_path / "report.html"
    text = path.read_text(encoding="utf-8")
    parse_report(text)
    assert "Position uncertainty" in text
    assert "without a reference" in text
    cable = SurveyedPath(
        points_n=np.array([[0.0, 0.0], [40.0, 0.0], [40.0, 10.0], [0.0, 10.0]]),
        description="cable.csv",
    )
    content = build_content(estimates, reference=cable, data=data, config=config, inputs=_inputs())
    text = render_report(content)
    parse_report(text)
    assert "RMS distance to path" in text
    assert content.evaluations["isam2"].metrics.as_dict()["kind"] == "path"


def test_inputs_hash_the_config_file(tmp_path: Path) -> None:
    config_file = tmp_path / "vehicle.toml"
    config_file.write_bytes(b"[vehicle]\n")
    inputs = ReportInputs.collect([tmp_path / "a.bag"], config_file)
    assert inputs.config_sha256 == hashlib.sha256(b"[vehicle]\n").hexdigest()
    assert inputs.bags == (str(tmp_path / "a.bag"),)
    assert inputs.config_path == str(config_file)


def test_error_panels_follow_the_error_not_an_exploding_band() -> None:
    from smoother.report.figures import _error_axis_half_range, _value_axis_limits

    error = np.linspace(-0.5, 1.0, 1000)
    sigma = np.full(1000, 0.1)
    assert _error_axis_half_range(error, sigma) == pytest.approx(1.15)  # the band is inside
    sigma[:10] = 1e12  # a start where the estimator knows nothing (1 % of the stamps)
    assert _error_axis_half_range(error, sigma) == pytest.approx(1.15)
    wide = np.full(1000, 10.0)  # far too pessimistic: show the band up to 3x the error
    assert _error_axis_half_range(error, wide) == pytest.approx(3.0)
    assert _error_axis_half_range(None, np.full(1000, 0.2)) == pytest.approx(0.63)
    low, high = _value_axis_limits([np.array([0.1, 0.2])], [np.array([1e20, 0.01, 0.01])])
    assert low < 0.1 and high > 0.2
    assert high - low < 1.0
