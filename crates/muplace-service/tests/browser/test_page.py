"""The service's page in a real headless Chromium, used as a person would: evaluate, optimise with progress,
cancel with a normal click while events stream, a bad spec then a good one, a spec that tries to inject markup,
and a server that needs a token."""

from __future__ import annotations

import subprocess
import urllib.error
import urllib.request

from conftest import EXAMPLES, ROOT, Server, Watched, cli, start_server, stop_server
from playwright.sync_api import Page, expect
from playwright.sync_api import TimeoutError as PlaywrightTimeout

SHOULDER = (EXAMPLES / "shoulder.toml").read_text()
A1 = (EXAMPLES / "A1.toml").read_text()
#: A quick optimisation: the cube of A1 with a small budget (the page's resolution field says 5 mm).
QUICK = A1 + "\n[optimise]\nbudget = 300\nseed = 3\n"
#: An optimisation that outlasts every test that cancels it: the repository's tests/fixtures/long-optimisation.toml,
#: the shoulder scored and explored at 0.6 mm with the largest budget (about 40 s of search on two cores).
LONG = (ROOT / "tests" / "fixtures" / "long-optimisation.toml").read_text()
BAD = "[[part]]\nshape = \"sphere\"\nradus = 3.0\n[placement]\nposition = [0.0, 0.0, 150.0]\n"
INJECTION_NAME = "<img src=x onerror=\"window.__pwned = 1\"><script>window.__pwned = 2</script>"
TOKEN = "browser-test-token-0123456789"


def state(page: Page) -> str:
    return page.locator("#result").get_attribute("data-state") or ""


def wait_state(page: Page, *states: str, timeout: float = 120_000) -> str:
    page.wait_for_function(
        "(states) => states.includes(document.getElementById('result').dataset.state)", arg=list(states),
        timeout=timeout,
    )
    return state(page)


def open_idle(page: Page, base: str) -> None:
    """The page with its examples loaded, not yet evaluated."""
    page.goto(base + "/?noevaluate")
    expect(page.locator("#example option")).to_have_count(8)
    assert state(page) == "idle"


def assert_no_result(page: Page) -> None:
    """Nothing of an earlier result is on show: table, histogram, figure, caption, job box."""
    assert page.locator("#table tbody tr").count() == 0
    assert page.locator("#hist > *").count() == 0
    expect(page.locator("#results")).to_be_hidden()
    expect(page.locator("#figure-box")).to_be_hidden()
    assert page.locator("#figure").get_attribute("src") is None, "no image source, so no broken image"
    assert page.locator("#figure-note").text_content() == ""


def assert_figure_loaded(page: Page) -> None:
    expect(page.locator("#figure-box")).to_be_visible()
    page.wait_for_function("document.getElementById('figure').complete")
    assert page.locator("#figure").evaluate("(img) => img.naturalWidth") == 1800


def assert_histogram_keeps_its_shape(page: Page) -> None:
    """The histogram scales uniformly: its box keeps the viewBox's aspect ratio, so its text is not stretched."""
    box = page.locator("#hist").bounding_box()
    assert box is not None and abs(box["width"] / box["height"] - 330 / 130) < 0.02, box


def evaluate(page: Page, spec: str, resolution: str = "") -> str:
    page.fill("#spec", spec)
    page.fill("#resolution", resolution)
    page.click("#evaluate")
    return wait_state(page, "done", "failed")


def cancel_the_running_job(page: Page) -> None:
    """Click Cancel on the running job's box until the service has the request (the job says
    ``cancel_requested``). A click can land on a box that is being replaced by the next render; the job's own
    state then says the request never arrived, and the click is repeated."""
    for _ in range(5):
        page.locator("#job #cancel").click(delay=100)
        try:
            page.wait_for_function("() => view.job && view.job.cancel_requested", timeout=5_000)
            return
        except PlaywrightTimeout:
            continue
    raise AssertionError("the service never saw the job's cancel request")


def table_text(page: Page) -> str:
    return page.locator("#table").inner_text()


def test_evaluate_a_spec_then_open_the_figure_full_size(server: Server, watched: Watched, shots) -> None:
    page = watched.page
    open_idle(page, server.url)
    # Before the first evaluation: no figure at all (no broken image), a word on what to do.
    assert_no_result(page)
    expect(page.locator("#message")).to_contain_text("Evaluate")
    shots(page, "service-idle.png")
    assert evaluate(page, SHOULDER) == "done"
    expect(page.locator("#result-title")).to_have_text("Evaluation of the spec's placement")
    assert "μ_v" in table_text(page) and "part glenohumeral" in table_text(page)
    bins = page.evaluate("view.report.histogram.volume_fraction.length")
    assert bins > 1 and page.locator("#hist rect").count() == bins
    assert_figure_loaded(page)
    expect(page.locator("#error")).to_be_hidden()
    assert_histogram_keeps_its_shape(page)
    # The figure opens full size in a dialog, and closes again.
    page.click("#figure-open")
    expect(page.locator("#figure-dialog")).to_be_visible()
    page.wait_for_function("document.getElementById('figure-full').complete")
    full = page.locator("#figure-full").bounding_box()
    assert full is not None and round(full["width"]) == 1800, full
    shots(page, "service-figure-full.png")
    page.click("#figure-close")
    expect(page.locator("#figure-dialog")).to_be_hidden()
    shots(page, "service-evaluated.png")
    assert watched.errors == []


def test_layout_holds_at_800_px(server: Server, watched: Watched, shots) -> None:
    page = watched.page
    page.set_viewport_size({"width": 800, "height": 1000})
    page.goto(server.url + "/")
    assert wait_state(page, "done", "failed") == "done"
    assert_figure_loaded(page)
    # Nothing wider than the window; the histogram keeps its shape; the figure fits.
    assert page.evaluate("document.documentElement.scrollWidth") <= 800
    assert_histogram_keeps_its_shape(page)
    fig = page.locator("#figure").bounding_box()
    assert fig is not None and fig["x"] >= 0 and fig["x"] + fig["width"] <= 800, fig
    shots(page, "service-800px.png")
    assert watched.errors == []


def test_optimise_shows_progress_then_the_result(server: Server, watched: Watched, shots) -> None:
    page = watched.page
    open_idle(page, server.url)
    assert evaluate(page, QUICK, "5") == "done"
    page.click("#optimise")
    assert wait_state(page, "optimising", "done") in ("optimising", "done")
    # While it runs (if it still does: the job is quick): both actions are disabled, the earlier evaluation is gone.
    # One snapshot, so that the job cannot end between the looks.
    snap = page.evaluate(
        "() => ({ state: document.getElementById('result').dataset.state,"
        " optimise: document.getElementById('optimise').disabled,"
        " evaluate: document.getElementById('evaluate').disabled,"
        " rows: document.querySelectorAll('#table tbody tr').length })"
    )
    if snap["state"] == "optimising":
        assert snap["optimise"] and snap["evaluate"] and snap["rows"] == 0, snap
    assert wait_state(page, "done", "failed", "cancelled") == "done"
    expect(page.locator("#result-title")).to_have_text("Optimised placement")
    status = page.locator("#job .status")
    expect(status).to_have_text("done")
    numbers = page.locator("#job .numbers").text_content() or ""
    assert "polishing" not in numbers and "evaluations" in numbers, numbers
    # A finished job fills its bar; an early stop is said in words.
    assert page.locator("#job progress").evaluate("(p) => p.value") == 1
    converged, evaluations, budget = page.evaluate(
        "[view.job.result.optimiser.converged, view.job.progress.evaluations, view.job.progress.budget]"
    )
    early = converged and evaluations < budget
    assert ("stopped early" in numbers) == early, numbers
    assert ("stopped early" in (page.locator("#message").text_content() or "")) == early
    expect(page.locator("#cancel")).to_be_hidden()
    assert "baseline μ_v" in table_text(page) and "optimiser" in table_text(page)
    assert_figure_loaded(page)
    expect(page.locator("#optimise")).to_be_enabled()
    shots(page, "service-screenshot.png")
    assert watched.errors == []


def test_cancel_with_a_normal_click_while_events_stream(server: Server, watched: Watched, shots) -> None:
    page = watched.page
    open_idle(page, server.url)
    page.fill("#spec", LONG)
    page.fill("#resolution", "")
    for press_ms in (60, 100, 150):
        page.click("#optimise")
        assert wait_state(page, "optimising") == "optimising"
        cancel = page.locator("#cancel")
        expect(cancel).to_be_visible()
        # Wait until progress streams in: several events change the numbers while the button stays the same.
        handle = cancel.element_handle()
        seen: set[str] = set()
        while len(seen) < 3:
            page.wait_for_function(
                "(seen) => { const t = document.querySelector('#job .numbers').textContent;"
                " return /^[1-9]/.test(t) && !seen.includes(t); }",
                arg=sorted(seen),
            )
            seen.add(page.locator("#job .numbers").text_content() or "")
        assert handle is not None and handle.evaluate("(b) => b.isConnected"), "the Cancel button was rebuilt"
        # A long job: certainly still running here, with both actions disabled.
        expect(page.locator("#optimise")).to_be_disabled()
        expect(page.locator("#evaluate")).to_be_disabled()
        if press_ms == 100:
            shots(page, "service-optimising.png")
        # A person's click: the button held down for press_ms while events keep arriving.
        page.click("#cancel", delay=press_ms)
        assert wait_state(page, "cancelled", "done", "failed", timeout=60_000) == "cancelled", press_ms
        expect(page.locator("#job .status")).to_have_text("cancelled")
        expect(page.locator("#result-title")).to_have_text("Best placement found before the cancel")
        expect(page.locator("#cancel")).to_be_hidden()
        assert "not converged" in table_text(page)
        expect(page.locator("#optimise")).to_be_enabled()
    assert_figure_loaded(page)
    shots(page, "service-cancelled.png")
    assert watched.errors == []


def test_a_bad_spec_then_a_good_one_leaves_nothing_stale(server: Server, watched: Watched, shots) -> None:
    page = watched.page
    open_idle(page, server.url)
    assert evaluate(page, QUICK, "5") == "done"
    assert_figure_loaded(page)
    # A bad spec: the earlier result goes, the error says what and where.
    assert evaluate(page, BAD, "5") == "failed"
    assert_no_result(page)
    expect(page.locator("#job")).to_be_hidden()
    expect(page.locator("#error")).to_contain_text("400 bad_spec: request.toml:3:1: unknown field `radus`")
    expect(page.locator("#result-title")).to_have_text("The spec was not evaluated")
    shots(page, "service-failed.png")
    # A bad spec sent to the optimiser: refused, shown the same way.
    page.click("#optimise")
    assert wait_state(page, "failed") == "failed"
    expect(page.locator("#error")).to_contain_text("unknown field `radus`")
    assert_no_result(page)
    # A good spec clears the error.
    assert evaluate(page, QUICK, "5") == "done"
    expect(page.locator("#error")).to_be_hidden()
    assert "μ_v" in table_text(page)
    # A finished optimisation, then a new one: the new job never shows the old job's result.
    page.click("#optimise")
    assert wait_state(page, "done", "failed", "cancelled") == "done"
    old_job = page.evaluate("view.job.id")
    page.fill("#spec", LONG)
    page.fill("#resolution", "")
    page.click("#optimise")
    page.wait_for_function("(old) => view.job && view.job.id !== old", arg=old_job)
    assert state(page) == "optimising"
    assert_no_result(page)
    expect(page.locator("#result-title")).to_have_text("Optimising the placement")
    cancel_the_running_job(page)
    assert wait_state(page, "cancelled", "done", "failed") == "cancelled"
    assert watched.errors == []


def test_an_injected_name_is_shown_as_text_and_runs_nothing(server: Server, watched: Watched) -> None:
    page = watched.page
    open_idle(page, server.url)
    spec = A1.replace('name = "cube"', f"name = '{INJECTION_NAME}'")  # a TOML literal string: the text as it is
    assert INJECTION_NAME in spec
    assert evaluate(page, spec, "5") == "done"
    # The name is in the table as text: no element was made of it, no script ran.
    assert f"part {INJECTION_NAME}" in table_text(page)
    assert page.locator("#table img, #table script").count() == 0
    assert page.locator("img[src='x']").count() == 0
    assert page.evaluate("window.__pwned") is None
    # The same name in an error message (a part that the spec refuses) is text too.
    bad = spec.replace('shape = "box"', 'shape = "torus"')
    assert evaluate(page, bad, "5") == "failed"
    assert page.locator("#error *").count() == 0
    assert page.evaluate("window.__pwned") is None
    assert watched.errors == []


def get_status(url: str, headers: dict[str, str]) -> int:
    try:
        with urllib.request.urlopen(urllib.request.Request(url, headers=headers)) as r:
            return r.status
    except urllib.error.HTTPError as e:
        return e.code


def test_a_server_with_a_token(watched: Watched, shots) -> None:
    # Without a token, a non-loopback address is refused before anything is bound.
    refused = subprocess.run(
        [cli(), "serve", "--addr", "0.0.0.0:0"], capture_output=True, text=True, timeout=60,
        env={"PATH": "/usr/bin:/bin"},
    )
    assert refused.returncode != 0 and "needs a token" in refused.stderr, refused.stderr
    server = start_server(env={"MUPLACE_TOKEN": TOKEN})
    try:
        assert get_status(server.url + "/v1/devices", {}) == 401
        assert get_status(server.url + "/v1/devices", {"Authorization": "Bearer wrong-token-0123456789"}) == 401
        assert get_status(server.url + "/v1/devices", {"Authorization": f"Bearer {TOKEN}"}) == 200
        assert get_status(server.url + "/healthz", {}) == 200
        page = watched.page
        page.goto(server.url + "/")
        # The page asks for the token; until then it is idle, with no figure.
        expect(page.locator("#token-form")).to_be_visible()
        assert state(page) == "idle"
        assert_no_result(page)
        shots(page, "service-token.png")
        # A wrong token is refused and asked for again; the right one is asked for once and then used throughout.
        page.fill("#token", "wrong-token-0123456789")
        page.click("#token-form button")
        expect(page.locator("#token-note")).to_contain_text("refused")
        expect(page.locator("#token-form")).to_be_visible()
        page.fill("#token", TOKEN)
        page.click("#token-form button")
        assert wait_state(page, "done", "failed") == "done"
        expect(page.locator("#token-form")).to_be_hidden()
        assert_figure_loaded(page)
        page.fill("#spec", QUICK)
        page.fill("#resolution", "5")
        page.click("#optimise")
        assert wait_state(page, "done", "failed", "cancelled") == "done"
        expect(page.locator("#token-form")).to_be_hidden()
        assert_figure_loaded(page)
        assert watched.errors == []
    finally:
        stop_server(server)
