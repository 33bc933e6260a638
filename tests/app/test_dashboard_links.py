"""The dashboard links to the batch-study page and the offline API docs, and both are served."""

import re

from fastapi.testclient import TestClient

from app.server import create_app


def test_dashboard_links_resolve():
    with TestClient(create_app(), base_url="http://127.0.0.1") as client:
        page = client.get("/").text
        links = set(re.findall(r'<a class="button"[^>]* href="([^"]+)"', page))
        assert links == {"study.html#from=dashboard", "docs"}  # the study page starts from the current design
        for link in links:
            answer = client.get("/" + link.split("#")[0])
            assert answer.status_code == 200 and "<html" in answer.text.lower()
