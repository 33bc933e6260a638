"""Issue 17, findings 5 and 8, in real headless Chromium against the real server.

- Stored XSS: a study named ``<img src=x onerror=...>`` ran its script on the study page
  (``innerHTML``). The name is now text, every page carries a Content-Security-Policy
  without 'unsafe-inline' for scripts, and the script never runs: not in the list of
  studies, not in the results' title, not on the dashboard.
- /docs (Swagger UI) still renders under that policy: its start script is a file.
- An evicted live session (more than MAX_SESSIONS tabs) answered 404 to every update of the
  tab until it was reloaded. The page now opens a new session and sends the request again,
  keeping its state.
"""

from __future__ import annotations

import httpx
import pytest

from app.live.sessions import MAX_SESSIONS

pytestmark = pytest.mark.browser

PAYLOAD = "<img src=x onerror=\"window.__xss = (window.__xss || 0) + 1; document.title = 'pwned'\">"


def _csp_console(page) -> list[str]:
    messages = []
    page.on("console", lambda m: messages.append(m.text) if "Content Security Policy" in m.text else None)
    return messages


def test_a_study_named_like_a_script_never_runs_it(server_url, new_browser):
    with httpx.Client(base_url=server_url, timeout=60) as http:
        job = http.post("/api/v1/studies", json={"name": PAYLOAD, "axes": [{"path": "deorbit.mass_kg", "values": [1.5, 2.0]}],
                                                 "outputs": ["sizing.total_mass_kg"]})
        assert job.status_code == 202, job.text
        job_id = job.json()["id"]
        page_headers = http.get("/study.html").headers
    csp = page_headers["content-security-policy"]
    assert "script-src 'self'" in csp and "unsafe-inline" not in csp.split("script-src", 1)[1].split(";", 1)[0]

    page = new_browser().new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{server_url}/study.html#job={job_id}")
    page.wait_for_function("([id, name]) => [...document.querySelectorAll('#jobs li')].some((li) => li.textContent.startsWith(name))",
                           arg=[job_id, PAYLOAD], timeout=60_000)
    page.wait_for_function("(name) => document.querySelector('#job-title').textContent.includes(name)", arg=PAYLOAD, timeout=60_000)
    page.wait_for_function("() => document.querySelector('#job-line .state').textContent === 'done'", timeout=120_000)
    page.wait_for_function("() => document.querySelectorAll('#table tr').length === 3", timeout=60_000)  # header + 2 rows
    assert page.evaluate("window.__xss") is None and page.title() != "pwned"
    assert page.locator("#jobs img, #job-title img, #job-line img").count() == 0
    assert errors == []

    # The dashboard and /docs load under the same policy, without a single violation.
    for path, ready in (("/", "body[data-ready='1']"), ("/docs", ".opblock")):
        other = new_browser().new_page()
        violations = _csp_console(other)
        other.goto(server_url + path)
        other.wait_for_selector(ready, timeout=60_000)
        assert violations == [], (path, violations)
        assert other.evaluate("window.__xss") is None


def test_an_evicted_session_is_recreated_without_losing_the_tabs_state(server_url, new_browser, open_dashboard):
    dash = open_dashboard(new_browser())
    dash.set_number("gas_moles", 7.5)
    dash.wait_settled()
    first = dash.page.evaluate("document.body.dataset.session")
    with httpx.Client(base_url=server_url, timeout=60) as http:
        for _ in range(5):  # other tabs open (the page's viewer check keeps its session recent: a few rounds)
            for _ in range(MAX_SESSIONS):
                assert http.post("/live/sessions", json={}).status_code == 200
            if http.get(f"/live/sessions/{first}").status_code == 404:
                break
        assert http.get(f"/live/sessions/{first}").status_code == 404
    dash.set_number("sail_scale", 1.5)
    dash.wait_settled()
    second = dash.page.evaluate("document.body.dataset.session")
    assert second != first and dash.page.evaluate("document.body.dataset.sessionRenewals") == "1"
    state = dash.page.evaluate("window.idsice.state()")
    assert state["scenario"]["frame"]["gas_moles"] == 7.5 and state["scenario"]["spacecraft"]["sail_scale"] == 1.5
    assert "unknown live session" not in dash.page.locator("#status").inner_text()
    with httpx.Client(base_url=server_url, timeout=60) as http:
        status = http.get(f"/live/sessions/{second}").json()
    assert status["latest_seq"] == dash.page.evaluate("window.idsice.seq()")
    dash.wait_refined()  # the slow parts follow on the new session too
    dash.wait_viewer()  # and its 3D view joined the new session
