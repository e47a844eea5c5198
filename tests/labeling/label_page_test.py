#!/usr/bin/python3
"""The labeling page in a real browser (headless Chromium through WebDriver).

  label_page_test.py truth       KEYPOSE SCAN WORK [SCREENSHOTS]
  label_page_test.py wrong-click KEYPOSE SCAN WORK [SCREENSHOTS]

truth: `label run --serve` on a synthetic scan; the test clicks every keypoint at its true
position (projected here from the scan's truth.json, independently of the tool) in every view
with real mouse events, zooming and panning on the way; checks the reprojections the page draws
in views not yet clicked, bad API requests, saving, a reload and a stale page; presses Done; then
`label triangulate --truth` must put every keypoint within 1.5 mm of the truth.

wrong-click: `label serve`; one click 30 px off, which the page must flag, and after saving
`label triangulate` must reject the scan naming that keypoint and view. Also undo and dragging a
point. SCREENSHOTS, if given, receives PNGs of the page.
"""
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
import urllib.error
import urllib.request

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.actions.action_builder import ActionBuilder
from selenium.webdriver.common.actions.wheel_input import ScrollOrigin
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys


def fail(msg):
    print("FAIL: " + msg, file=sys.stderr)
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)


# ---- the truth, independently of the tool ----
def read_camera(scan):
    text = open(os.path.join(scan, "data_params.pbtxt")).read()
    cam = re.search(r"camera\s*\{([^}]*)\}", text).group(1)
    return {k: float(re.search(k + r":\s*([-0-9.eE+]+)", cam).group(1)) for k in ("fx", "fy", "cx", "cy")}


def true_pixels(scan):
    """{frame id: [(u, v) of each keypoint in the left image]} from truth.json."""
    truth = json.load(open(os.path.join(scan, "truth.json")))
    cam = read_camera(scan)
    out = {}
    for f in truth["frames"]:
        m = f["world_to_left"]
        pts = []
        for x in truth["keypoints_world"]:
            c = [m[4 * r] * x[0] + m[4 * r + 1] * x[1] + m[4 * r + 2] * x[2] + m[4 * r + 3] for r in range(3)]
            pts.append((cam["fx"] * c[0] / c[2] + cam["cx"], cam["fy"] * c[1] / c[2] + cam["cy"]))
        out[f["id"]] = pts
    return out


# ---- the server ----
def start(cmd):
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    deadline = time.time() + 180
    while time.time() < deadline:
        line = proc.stdout.readline()
        if not line:
            fail("the server stopped before it listened:\n" + "".join(lines))
        lines.append(line)
        m = re.search(r"open (http://\S+)", line)
        if m:
            return proc, m.group(1), lines
    fail("no URL from the server in 180 s")


def finish(proc, lines, what):
    try:
        rest, _ = proc.communicate(timeout=180)
    except subprocess.TimeoutExpired:
        proc.kill()
        fail(what + " did not end after Done")
    out = "".join(lines) + rest
    check(proc.returncode == 0, f"{what} exited {proc.returncode}:\n{out}")
    return out


def request(url, body=None, content_type="application/json"):
    data = None if body is None else (body if isinstance(body, bytes) else json.dumps(body).encode())
    req = urllib.request.Request(url, data=data, headers={"Content-Type": content_type} if data else {})
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def check_bad_requests(url):
    for path, body, ctype, status in [
        ("api/triangulate", b"{not json", "application/json", 400),
        ("api/triangulate", {"clicks": {"format": "keypose-clicks", "keypoints": 2, "views": 3}}, "application/json", 400),
        ("api/triangulate", {"clicks": {"format": "keypose-clicks", "keypoints": 2, "views": [
            {"frame": "999999", "points": [[1, 2], None]}]}}, "application/json", 400),
        ("api/triangulate", {"clicks": {"format": "keypose-clicks", "keypoints": 2, "views": [
            {"frame": "000001", "points": [[1e308, "x"], None]}]}}, "application/json", 400),
        ("api/save", {"scan_id": 7}, "application/json", 409),
        ("api/save", b"[]", "text/plain", 415),
        ("api/image/../../etc/passwd", None, None, 404),
        ("api/image/000099_L", None, None, 404),
        ("nothing/here", None, None, 404),
    ]:
        got, j = request(url + path, body, ctype)
        check(got == status and isinstance(j.get("error"), str) and j["error"],
              f"{path} {body!r}: expected {status} with an error message, got {got} {j}")
    got, _ = request(url + "api/session")
    check(got == 200, "the server stopped answering after bad requests")


# ---- the browser ----
def browser():
    o = webdriver.ChromeOptions()
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1400,1000"):
        o.add_argument(a)
    return webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=o)


class Page:
    def __init__(self, driver, url):
        self.d = driver
        self.d.get(url)
        self.wait(lambda: self.js("return window.kp && window.kp.ready"), "the page to load")
        self.canvas = self.d.find_element(By.ID, "view")

    def js(self, script, *args):
        return self.d.execute_script(script, *args)

    def wait(self, cond, what, timeout=30):
        deadline = time.time() + timeout
        while time.time() < deadline:
            if cond():
                return
            time.sleep(0.05)
        status = self.js("return document.getElementById('status').textContent")
        fail(f"timed out waiting for {what} (page status: {status})")

    def state(self):
        self.wait(lambda: not self.js("return window.kp.busy()"), "the live triangulation")
        return self.js("return window.kp.state()")

    def client(self, u, v):
        p = self.js("return window.kp.imageToClient(arguments[0], arguments[1])", u, v)
        return p["x"], p["y"]

    def stage(self):
        r = self.js("return document.getElementById('view').getBoundingClientRect().toJSON()")
        return r["left"], r["top"], r["right"], r["bottom"]

    def pointer(self, steps):
        """Real pointer events: steps of ("move", x, y), ("down",), ("up",)."""
        a = ActionBuilder(self.d)
        for s in steps:
            if s[0] == "move":
                a.pointer_action.move_to_location(int(round(s[1])), int(round(s[2])))
            elif s[0] == "down":
                a.pointer_action.pointer_down()
            else:
                a.pointer_action.pointer_up()
        a.perform()

    def click_image(self, u, v):
        x, y = self.client(u, v)
        self.pointer([("move", x, y), ("down",), ("up",)])

    def drag(self, x0, y0, x1, y1):
        steps = [("move", x0, y0), ("down",)]
        steps += [("move", x0 + (x1 - x0) * t / 5, y0 + (y1 - y0) * t / 5) for t in range(1, 6)]
        self.pointer(steps + [("up",)])

    def zoom_at(self, u, v, clicks):
        x, y = self.client(u, v)
        for _ in range(clicks):
            ActionChains(self.d).scroll_from_origin(ScrollOrigin.from_viewport(int(x), int(y)), 0, -300).perform()

    def bring_into_view(self, u, v):
        """Pans with mouse drags until (u, v) sits well inside the canvas. True if it panned."""
        l, t, r, b = self.stage()
        reach_x, reach_y = (r - l) / 2 - 70, (b - t) / 2 - 70
        panned = False
        for _ in range(12):
            x, y = self.client(u, v)
            if l + 60 < x < r - 60 and t + 60 < y < b - 60:
                return panned
            dx = max(-reach_x, min(reach_x, (l + r) / 2 - x))
            dy = max(-reach_y, min(reach_y, (t + b) / 2 - y))
            # Start on empty image: on the side the image moves away from, off any clicked point.
            x0 = l + 60 if dx > 0 else r - 60
            y0 = t + 60 if dy > 0 else b - 60
            clicks = [self.client(c["u"], c["v"]) for c in self.state()["drawn"] if c["kind"] == "click"]
            while any(math.dist((x0, y0), c) < 25 for c in clicks):
                y0 += 30 if dy > 0 else -30
            self.drag(x0, y0, x0 + dx, y0 + dy)
            panned = True
        fail(f"panning did not bring ({u:.0f}, {v:.0f}) into view")

    def key(self, k):
        ActionChains(self.d).send_keys(k).perform()

    def screenshot(self, folder, name):
        if folder:
            os.makedirs(folder, exist_ok=True)
            self.d.save_screenshot(os.path.join(folder, name))


def label_all(page, truth, offsets=None, shots=None):
    """Clicks every keypoint of every view at its truth (+ offsets[(view, k)]); returns the views."""
    offsets = offsets or {}
    s = page.state()
    views = s["views"]
    for i, key in enumerate(views):
        if i > 0:
            page.key("n")
        s = page.state()
        check(s["view"] == i, f"'n' should show view {i}, the page shows {s['view']}")
        frame = key[:-2]
        pts = truth[frame]
        if i == 0:
            mu = [sum(p[0] for p in pts) / len(pts), sum(p[1] for p in pts) / len(pts)]
            z0 = s["zoom"]
            page.zoom_at(mu[0], mu[1], 4)
            check(page.state()["zoom"] > 2.5 * z0, "the wheel did not zoom in")
            # A drag on the image pans it by exactly the drag.
            before = page.client(mu[0], mu[1])
            l, t, r, b = page.stage()
            page.drag(l + 80, t + 80, l + 200, t + 140)
            after = page.client(mu[0], mu[1])
            check(math.dist((after[0] - before[0], after[1] - before[1]), (120, 60)) < 1.5,
                  f"a drag of (120, 60) px moved the image by {after[0] - before[0]:.1f}, {after[1] - before[1]:.1f}")
        if i >= 2:
            # Two views clicked: the page draws each keypoint where it must be in this view.
            drawn = [d for d in s["drawn"] if d["kind"] == "reprojection"]
            check(len(drawn) == len(pts), f"view {key}: {len(drawn)} reprojections drawn for {len(pts)} keypoints")
            for d in drawn:
                if any((j, d["keypoint"]) in offsets for j in range(i)):
                    continue  # triangulated from a deliberately moved click
                e = math.dist((d["u"], d["v"]), pts[d["keypoint"]])
                check(e < 2.0, f"view {key}: keypoint {d['keypoint']} drawn {e:.2f} px from the truth")
        if shots and i == 3:  # the keypoints predicted in a view before it is clicked
            page.bring_into_view(sum(p[0] for p in pts) / len(pts), sum(p[1] for p in pts) / len(pts))
            page.screenshot(*shots)
        for k, p in enumerate(pts):
            check(page.state()["keypoint"] == k, f"view {key}: the page should ask for keypoint {k}")
            du, dv = offsets.get((i, k), (0, 0))
            page.bring_into_view(p[0] + du, p[1] + dv)
            page.click_image(p[0] + du, p[1] + dv)
    return views


def truth_scenario(keypose, scan, work, shots):
    truth = true_pixels(scan)
    shutil.rmtree(work, ignore_errors=True)
    proc, url, lines = start([keypose, "label", "run", "--serve", "--scan", scan, "--out", work, "--port", "0",
                              "--cad", os.path.join(scan, "object.obj"), "--truth", os.path.join(scan, "truth.json"),
                              "--overwrite", "--quiet"])
    check(url.startswith("http://127.0.0.1:"), f"the server should listen on localhost only, said {url}")
    check_bad_requests(url)
    d = browser()
    try:
        page = Page(d, url)
        label_all(page, truth, shots=(shots, "label_page.png") if shots else None)
        s = page.state()
        check(s["tri"]["accepted"] and not s["tri"]["flagged"], f"true clicks not accepted: {s['tri']}")
        check("would accept" in s["verdict"], f"the verdict should say accept: {s['verdict']}")
        for k in s["tri"]["keypoints"]:
            check(k["rmse_px"] < 1.0, f"keypoint {k['index']}: RMSE {k['rmse_px']} px from true clicks")
        d.find_element(By.ID, "save").click()
        page.wait(lambda: page.js("return !window.kp.state().dirty"), "the save")
        check("saved" in page.state()["status"], "the page does not say saved: " + page.state()["status"])
        points = page.state()["points"]
        revision = page.state()["revision"]

        d.refresh()  # a reload shows the saved clicks
        page = Page(d, url)
        check(page.state()["points"] == points, "after a reload the page lost clicks")
        _, session = request(url + "api/session")
        saved = json.load(open(os.path.join(work, "clicks.json")))
        got, j = request(url + "api/save", {"scan_id": session["scan_id"], "revision": "none", "clicks": saved})
        check(got == 409 and "another page" in j["error"], f"a stale save should be refused: {got} {j}")
        check(page.state()["revision"] == revision, "the stale save changed the revision")
        # Another tab saves; this page is stale now and must say so instead of overwriting.
        other = json.loads(json.dumps(saved))
        other["views"][0]["points"][0][0] += 0.25
        got, j = request(url + "api/save", {"scan_id": session["scan_id"], "revision": revision, "clicks": other})
        check(got == 200, f"a save with the current revision failed: {got} {j}")
        ActionChains(d).key_down(Keys.CONTROL).send_keys("s").key_up(Keys.CONTROL).perform()
        page.wait(lambda: "not saved" in page.state()["status"], "the stale page's refusal")
        check("another page" in page.state()["status"], "the refusal should say why: " + page.state()["status"])
        d.refresh()
        page = Page(d, url)
        check(page.state()["points"][0][0][0] == points[0][0][0] + 0.25, "a reload should show the other tab's save")
        d.find_element(By.ID, "done").click()
        page.wait(lambda: page.state()["finished"], "Done")
    finally:
        d.quit()
    out = finish(proc, lines, "label run --serve")
    check("frames labelled" in out, "label run did not go on to propagate:\n" + out)

    r = subprocess.run([keypose, "label", "triangulate", "--scan", scan, "--out", work, "--truth",
                        os.path.join(scan, "truth.json")], capture_output=True, text=True)
    check(r.returncode == 0, f"label triangulate failed:\n{r.stdout}{r.stderr}")
    err = json.load(open(os.path.join(work, "truth_error.json")))
    check(err["max_mm"] < 1.5, f"labels {err['max_mm']:.2f} mm from the truth (at most 1.5 mm)")
    print(f"labelled in the browser: mean {err['mean_mm']:.2f} mm, max {err['max_mm']:.2f} mm from the truth")


def wrong_click_scenario(keypose, scan, work, shots):
    truth = true_pixels(scan)
    shutil.rmtree(work, ignore_errors=True)
    r = subprocess.run([keypose, "label", "detect", "--scan", scan, "--out", work, "--quiet"], capture_output=True,
                       text=True)
    check(r.returncode == 0, "label detect failed: " + r.stdout + r.stderr)
    proc, url, lines = start([keypose, "label", "serve", "--scan", scan, "--out", work, "--port", "0",
                              "--keypoints", "2", "--names", "top,bottom"])
    d = browser()
    try:
        page = Page(d, url)
        s = page.state()
        views = s["views"]
        # Undo: a click far off, undone, is gone.
        u0, v0 = truth[views[0][:-2]][0]
        page.click_image(u0 + 60, v0 + 60)
        check(page.state()["points"][0][0] is not None, "a click on the canvas placed nothing")
        page.key("u")
        check(page.state()["points"][0][0] is None, "u did not undo the click")
        page.key("s")  # keypoint 0 not visible here: the page goes on to keypoint 1
        check(page.state()["keypoint"] == 1, "s should skip to keypoint 1")
        page.key("u")
        check(page.state()["keypoint"] == 0, "u should go back to keypoint 0")
        wrong = (2, 0)
        label_all(page, truth, offsets={wrong: (24.0, -18.0), (1, 1): (9.0, 7.0)})
        # Drag the second view's keypoint 1 from where it was put onto its truth.
        for _ in range(len(views) - 2):
            page.key("p")
        s = page.state()
        check(s["viewKey"] == views[1], f"p should go back to view {views[1]}, shows {s['viewKey']}")
        p1 = truth[views[1][:-2]][1]
        page.bring_into_view(p1[0], p1[1])
        x0, y0 = page.client(p1[0] + 9.0, p1[1] + 7.0)
        x1, y1 = page.client(p1[0], p1[1])
        page.drag(x0, y0, x1, y1)
        s = page.state()
        moved = s["points"][1][1]
        check(math.dist(moved, p1) < 1.0, f"dragging the point left it {math.dist(moved, p1):.2f} px from its target")

        bad = views[wrong[0]]
        flagged = [(f["keypoint"], f["view"]) for f in s["tri"]["flagged"]]
        check(flagged == [(0, bad)], f"the wrong click should be the one flagged, got {flagged}")
        page.key("n")
        s = page.state()
        check(s["viewKey"] == bad, f"expected view {bad}, shows {s['viewKey']}")
        marks = [x for x in s["drawn"] if x["kind"] == "click" and x["flagged"]]
        check([m["keypoint"] for m in marks] == [0], f"the page should draw keypoint 0 flagged in {bad}: {s['drawn']}")
        check("would reject" in s["verdict"] and bad[:-2] in s["verdict"],
              f"the verdict should name the rejection and frame {bad[:-2]}: {s['verdict']}")
        page.screenshot(shots, "label_page_flagged.png")
        ActionChains(d).key_down(Keys.CONTROL).send_keys("s").key_up(Keys.CONTROL).perform()
        page.wait(lambda: page.js("return !window.kp.state().dirty"), "the save (Ctrl+S)")
        d.find_element(By.ID, "done").click()
        page.wait(lambda: page.state()["finished"], "Done")
    finally:
        d.quit()
    finish(proc, lines, "label serve")

    r = subprocess.run([keypose, "label", "triangulate", "--scan", scan, "--out", work], capture_output=True, text=True)
    out = r.stdout + r.stderr
    check(r.returncode != 0, "label triangulate accepted a scan with a click 30 px off:\n" + out)
    check("keypoint 0" in out and "frame " + bad[:-2] in out,
          f"the rejection should name keypoint 0 and frame {bad[:-2]}:\n{out}")
    print("the wrong click was flagged on the page and rejected by label triangulate")


if __name__ == "__main__":
    if len(sys.argv) < 5:
        fail(__doc__)
    scenario, keypose, scan, work = sys.argv[1:5]
    shots = sys.argv[5] if len(sys.argv) > 5 else None
    {"truth": truth_scenario, "wrong-click": wrong_click_scenario}[scenario](keypose, scan, work, shots)
