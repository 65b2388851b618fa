"""The page in a real headless Chromium (Debian's /usr/bin/chromium through Playwright): three
users join, draw their rectangles with the mouse, the cycle runs, every page shows the same
chosen frame and each user's own satisfaction; they vote and see the consensus region; a
name full of markup stays text. Set CAMPLAN_SCREENSHOTS=docs to refresh docs/serve_*.png."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import httpx
import pytest
from service_support import PANORAMA, running, wait_for

from camplan.service.app import ServiceConfig
from camplan.service.cycle import VotingSettings
from camplan.service.drivers import SimulatedCamera

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
MARKUP_NAME = '<img src=x onerror="window.pwned=1">'
USERS = {"ann": (120, 110, 330, 260), "bob": (180, 140, 380, 290),
         MARKUP_NAME: (1050, 300, 1250, 450)}

if os.environ.get("CI") == "true":  # under CI this test must run: fail loudly, never skip
    if not os.path.exists(CHROMIUM):
        raise RuntimeError(f"{CHROMIUM} is missing: .ci/run must install chromium")
    import playwright.sync_api as sync_api
else:
    if not os.path.exists(CHROMIUM):
        pytest.skip(f"{CHROMIUM} is not installed", allow_module_level=True)
    sync_api = pytest.importorskip("playwright.sync_api")


@pytest.fixture(scope="module")
def browser():
    """One headless Chromium (and Playwright driver) for the module's tests; each test opens
    its own context (its own storage, as a fresh browser profile would have)."""
    with sync_api.sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=CHROMIUM, headless=True,
                                              args=ARGS)
        try:
            yield chromium
        finally:
            chromium.close()


def draw(page, rect, width=1600):
    box = page.locator("#pano").bounding_box()
    k = box["width"] / width
    x0, y0, x1, y1 = (box["x"] + rect[0] * k, box["y"] + rect[1] * k,
                      box["x"] + rect[2] * k, box["y"] + rect[3] * k)
    page.mouse.move(x0, y0)
    page.mouse.down()
    page.mouse.move(x1, y1, steps=6)
    page.mouse.up()


def snapshot(page) -> dict:
    return page.evaluate("""() => ({cycle: document.body.dataset.cycle,
        frame: document.getElementById('frame').textContent,
        satisfaction: document.getElementById('satisfaction').textContent})""")


def test_three_users_steer_the_camera_and_vote(tmp_path, browser):
    config = ServiceConfig(driver=SimulatedCamera(PANORAMA, speed=(3000, 3000, 3000)),
                           db_path=tmp_path / "s.sqlite", panorama=PANORAMA,
                           cycle_seconds=0.5, method="grid",
                           voting=VotingSettings(cycles=1000))
    shots = tmp_path / "shots"
    shots.mkdir()
    with running(config) as url:
        context = browser.new_context(viewport={"width": 1400, "height": 820})
        try:
            pages = []
            for name, rect in USERS.items():
                page = context.new_page()
                page.goto(url)
                page.fill("#name", name)
                page.click("#join button")
                page.wait_for_selector("#me:not([hidden])")
                page.fill("#chat", f"{name[:3]} wants this")
                draw(page, rect)
                pages.append(page)
            with httpx.Client(base_url=url) as client:
                wait_for(lambda: len(client.get("/requests").json()["requests"]) == 3)
                ids = {r["name"]: r["user"] for r in client.get("/requests").json()["requests"]}
                rects = {r["name"]: r["rect"] for r in client.get("/requests").json()[
                    "requests"]}
                wait_for(lambda: any(len(f["users"]) == 3 for f in client.get(
                    "/history").json()["frames"]))
                # the drawn rectangles reached the server (to within a canvas pixel)
                for name, rect in USERS.items():
                    assert rects[name] == pytest.approx(rect, abs=2.5)
                # all pages at the same cycle: same frame, and each its own satisfaction
                def same_cycle() -> list[dict] | None:
                    shown = [snapshot(p) for p in pages]
                    if len({s["cycle"] for s in shown}) == 1 and shown[0]["satisfaction"] != "–":
                        return shown
                    return None

                shown = wait_for(same_cycle, step=0.03)
                cycle = int(shown[0]["cycle"])
                frame = next(f for f in client.get("/history").json()["frames"]
                             if f["cycle"] == cycle)
            expected = f"{frame['x']:.1f}, {frame['y']:.1f}, {frame['z']:.1f}"
            assert [s["frame"] for s in shown] == [expected] * 3
            for (name, _), s in zip(USERS.items(), shown, strict=True):
                mine = frame["satisfaction"][frame["users"].index(ids[name])]
                assert s["satisfaction"] == f"{mine:.3f}", name
            # the markup in a name is shown as text and never ran (the first page may get
            # the third user's join a moment after the cycle: wait for it, do not race it)
            pages[0].wait_for_function(
                "(name) => document.getElementById('people').textContent.includes(name)",
                arg=MARKUP_NAME, timeout=20000)
            people = pages[0].locator("#people").inner_text()
            assert MARKUP_NAME in people
            assert all(p.evaluate("() => window.pwned === undefined") for p in pages)
            pages[0].screenshot(path=str(shots / "serve_coopticon.png"))

            # voting: clicks on the live view become votels; two agree, one does not
            for page, (x, y) in zip(pages, [(100, 80), (104, 84), (260, 200)], strict=True):
                page.check("#voting")
                box = page.locator("#votes").bounding_box()
                page.mouse.click(box["x"] + x * box["width"] / 320,
                                 box["y"] + y * box["height"] / 240)
            page = pages[0]
            page.wait_for_function("() => document.getElementById('consensus')"
                                   ".textContent.includes('votels 2')", timeout=15000)
            text = page.locator("#consensus").inner_text()
            assert "ensemble #" in text
            # the ensemble region is painted on the voting layer around the agreeing votels
            red = page.evaluate("""() => {
                const v = S.votes, [rows, cols] = v.cells, w = 320 / cols, h = 240 / rows;
                const ctx = document.getElementById('votes').getContext('2d');
                for (let i = 0; i < v.labels.length; i++) {
                    if (v.labels[i] - 1 !== v.ensemble) continue;
                    const x = (i % cols + 0.5) * w, y = (Math.floor(i / cols) + 0.5) * h;
                    if (v.votels.every(([vx, vy]) => Math.hypot(vx - x, vy - y) > 7)) {
                        const p = ctx.getImageData(x, y, 1, 1).data;
                        return [p[0], p[1], p[2], p[3]];
                    }
                }
                return [0, 0, 0, 0];
            }""")
            assert red[3] > 0 and red[0] > red[1] and red[0] > red[2], red
            page.screenshot(path=str(shots / "serve_voting.png"))
            # a reload keeps who you are (the token lives in the tab's sessionStorage)
            pages[1].reload()
            pages[1].wait_for_selector("#me:not([hidden])")
            assert pages[1].locator("#my-name").inner_text() == "bob"
            pages[1].wait_for_function("() => document.getElementById('satisfaction')"
                                       ".textContent !== '–'", timeout=15000)
        finally:
            context.close()
    target = os.environ.get("CAMPLAN_SCREENSHOTS")
    if target:
        for shot in shots.iterdir():
            shutil.copy(shot, Path(target) / shot.name)


class JammedCamera(SimulatedCamera):
    def move_to(self, frame):
        raise RuntimeError("pan motor jammed")


def test_the_page_shows_a_camera_fault(tmp_path, browser):
    config = ServiceConfig(driver=JammedCamera(PANORAMA), db_path=tmp_path / "s.sqlite",
                           panorama=PANORAMA, cycle_seconds=0.3, method="grid")
    with running(config) as url:
        context = browser.new_context()
        try:
            page = context.new_page()
            page.goto(url)
            page.fill("#name", "ann")
            page.click("#join button")
            page.wait_for_selector("#me:not([hidden])")
            draw(page, (100, 100, 300, 250))
            page.wait_for_selector("#fault:not([hidden])", timeout=20000)
            assert page.locator("#fault").inner_text() == (
                "Camera fault: camera: RuntimeError: pan motor jammed")
            assert page.locator("#cycle").inner_text() != "–"  # the cycle goes on
        finally:
            context.close()
