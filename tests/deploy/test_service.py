"""The real server on 127.0.0.1, used over HTTP."""

import base64
from concurrent.futures import ThreadPoolExecutor

import httpx
import numpy as np
import pytest

from gripforce.data.images import encode_png
from tests.deploy.conftest import AUTH, serving


def files(left, right):
    return {
        "left": ("l.png", encode_png(left), "image/png"),
        "right": ("r.png", encode_png(right), "image/png"),
    }


def test_valid_request_with_decision(server):
    url, predictor, pairs = server
    r = httpx.post(
        f"{url}/v1/predict", files=files(*pairs[0]), data={"required_force_n": "5"}, headers=AUTH, timeout=30
    )
    assert r.status_code == 200, r.text
    body = r.json()
    want = predictor.predict(*pairs[0])
    assert body["prediction"]["force_n"] == pytest.approx(want.force_n, abs=1e-6)
    assert body["decision"]["action"] in ("PROCEED", "REGRIP") and body["decision"]["required_force_n"] == 5
    assert list(body)[0] == "safe_force_n" and body["safe_force_n"] == pytest.approx(
        max(0.0, want.lower_n - body["margin_n"]), abs=1e-6
    )
    assert (body["decision"]["action"] == "PROCEED") == (body["safe_force_n"] >= 5)
    raw = {
        side: {"shape": list(img.shape), "data": base64.b64encode(img.tobytes()).decode()}
        for side, img in zip(("left", "right"), pairs[0])
    }
    r = httpx.post(f"{url}/v1/predict/raw", json=raw, headers=AUTH, timeout=30)
    assert r.status_code == 200 and r.json()["prediction"]["force_n"] == pytest.approx(want.force_n, abs=1e-6)


def test_health_model_info_and_openapi(server):
    url, _, _ = server
    assert httpx.get(f"{url}/health").json()["status"] == "ok"
    info = httpx.get(f"{url}/v1/model", headers=AUTH).json()
    assert info["members"] == 2 and info["frame_size"] == [64, 48]
    spec = httpx.get(f"{url}/openapi.json").json()
    assert "/v1/predict" in spec["paths"] and "/v1/predict/raw" in spec["paths"]


def test_wrong_or_missing_token(server):
    url, _, pairs = server
    assert httpx.post(f"{url}/v1/predict", files=files(*pairs[0])).status_code == 401
    r = httpx.get(f"{url}/v1/model", headers={"Authorization": "Bearer nope"})
    assert r.status_code == 401 and "bearer token" in r.json()["detail"]


def test_bad_uploads_get_clear_4xx(server):
    url, _, pairs = server
    left, right = pairs[0]
    bad = {
        "left": ("l.png", b"\x89PNG\r\n\x1a\n garbage", "image/png"),
        "right": ("r.png", encode_png(right), "image/png"),
    }
    r = httpx.post(f"{url}/v1/predict", files=bad, headers=AUTH)
    assert r.status_code == 422 and r.json()["detail"] == "left: corrupt PNG (no IHDR header)"
    r = httpx.post(f"{url}/v1/predict", files=files(left[:24, :32], right), headers=AUTH)
    assert (
        r.status_code == 422
        and "left: image is 32x24 px: must be 64x48 px (width x height)" in r.json()["detail"]
    )
    r = httpx.post(
        f"{url}/v1/predict/raw",
        json={"left": {"shape": [48, 64, 3], "data": "AAAA"}, "right": {"shape": [48, 64, 3], "data": "!!"}},
        headers=AUTH,
    )
    assert r.status_code == 422 and r.json()["detail"].startswith(
        "left.data: String should have at least 12288 characters"
    )
    noise = np.random.default_rng(0).integers(
        0, 256, (400, 400, 3), dtype=np.uint8
    )  # ~480 kB of PNG: over the limit
    r = httpx.post(f"{url}/v1/predict", files=files(noise, right), headers=AUTH)
    assert r.status_code == 413 and "exceeds the limit" in r.json()["detail"]
    # still serving after all of that
    assert httpx.post(f"{url}/v1/predict", files=files(left, right), headers=AUTH).status_code == 200


def test_fifty_concurrent_requests_answered_correctly(server):
    url, predictor, pairs = server
    expected = [predictor.predict(*p).force_n for p in pairs]

    def one(i):
        with httpx.Client(timeout=60) as c:
            r = c.post(f"{url}/v1/predict", files=files(*pairs[i % len(pairs)]), headers=AUTH)
            return i, r.status_code, r.json()["prediction"]["force_n"]

    with ThreadPoolExecutor(max_workers=16) as pool:
        results = list(pool.map(one, range(50)))
    assert all(code == 200 for _, code, _ in results)
    for i, _, force in results:
        assert force == pytest.approx(expected[i % len(pairs)], abs=1e-6)


def test_the_surface_field_reaches_a_model_that_takes_it(prior_run, learn_data):
    from gripforce.data import Dataset
    from gripforce.deploy.predictor import Predictor

    predictor = Predictor.load(prior_run, "torch")
    with Dataset.open(learn_data) as ds:
        pair = ds.images(ds.trials()[0].id)
    with serving(predictor) as url:
        form = {"theta_deg": "5", "grip_force_n": "40"}
        r = httpx.post(
            f"{url}/v1/predict",
            files=files(*pair),
            data={**form, "surface": "lateral"},
            headers=AUTH,
            timeout=30,
        )
        assert r.status_code == 200, r.text
        assert r.json()["prediction"]["force_n"] == pytest.approx(
            predictor.predict(*pair, 5.0, 40.0, "lateral").force_n, abs=1e-6
        )
        r = httpx.post(f"{url}/v1/predict", files=files(*pair), data=form, headers=AUTH, timeout=30)
        assert r.status_code == 422 and r.json()["detail"].startswith(
            "surface: this model takes the gripped surface"
        )
        r = httpx.post(
            f"{url}/v1/predict", files=files(*pair), data={**form, "surface": "top"}, headers=AUTH, timeout=30
        )
        assert r.status_code == 422 and "surface" in r.json()["detail"]
        raw = {
            side: {"shape": list(img.shape), "data": base64.b64encode(img.tobytes()).decode()}
            for side, img in zip(("left", "right"), pair)
        }
        r = httpx.post(
            f"{url}/v1/predict/raw",
            json={**raw, "theta_deg": 5.0, "grip_force_n": 40.0, "surface": "face"},
            headers=AUTH,
            timeout=30,
        )
        assert r.status_code == 200, r.text
        assert r.json()["prediction"]["force_n"] == pytest.approx(
            predictor.predict(*pair, 5.0, 40.0, "face").force_n, abs=1e-6
        )
