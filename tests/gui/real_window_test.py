#!/usr/bin/env python3
"""The studio as a real window: Xvfb, a window manager (openbox), input from xdotool, screenshots with
ImageMagick's `import`, and the project file checked afterwards with Python's sqlite3.

    real_window_test.py BUILD_DIR OUT_DIR

A first-time user's session on the demo project: create a class (C, typed name, Return), label the
first cluster (1), mark it reviewed and go on (Return), extend the selection to the next tile
(Shift+Right) and merge (M), undo and redo the merge (Ctrl+Z, Ctrl+Shift+Z), zoom the tiles out
(Ctrl+-); create a second class, sort by "Most similar to the selected" and label the two tiles next
to the merged one with one key (Ctrl+click, Ctrl+click, 2); split a cluster through its preview (S,
Return, Return); move a sequence to a new cluster (N) and drag it back onto a tile (mouse down, move
in steps, up: the target tile lights while the drag is over it); open a page of class suggestions
(G), click its first tile, confirm it (Return); quit (Ctrl+Q); then reopen the project and quit again. Checked in the file: both classes,
the labels, the review, one merge that is not undone, the split, both moves, the suggestions
page's labels, nothing lost; the remembered tile size on reopening (the settings file). Every step leaves
a screenshot. Exit 0
on success, 1 on a failed check, 77 (ctest's skip) when Xvfb, openbox, xdotool or import is missing.
"""
import os
import pathlib
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import time

SKIP = 77


def need(*tools):
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        print("real_window_test: skipped, missing " + ", ".join(missing))
        sys.exit(SKIP)


def run(cmd, env, **kw):
    return subprocess.run(cmd, env=env, check=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kw)


def wait_window(env, name, timeout=60):
    end = time.time() + timeout
    while time.time() < end:
        r = subprocess.run(["xdotool", "search", "--onlyvisible", "--name", name], env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.DEVNULL, text=True)
        ids = r.stdout.split()
        if ids:
            return ids[-1]
        time.sleep(0.5)
    raise RuntimeError("no window named '%s' after %d s" % (name, timeout))


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    build, out = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    need("Xvfb", "openbox", "xdotool", "import")
    out.mkdir(parents=True, exist_ok=True)
    work = pathlib.Path(tempfile.mkdtemp(prefix="reef-window-"))
    env = dict(os.environ)
    env.pop("QT_QPA_PLATFORM", None)  # a real X window, not offscreen
    env["HOME"] = str(work / "home")
    env["XDG_CONFIG_HOME"] = str(work / "config")  # the remembered layout starts empty
    env["XDG_RUNTIME_DIR"] = str(work / "runtime")
    for d in ("home", "config", "runtime"):
        (work / d).mkdir(mode=0o700)
    display = None
    procs = []
    try:
        for n in range(91, 120):
            if not pathlib.Path("/tmp/.X11-unix/X%d" % n).exists() and not pathlib.Path("/tmp/.X%d-lock" % n).exists():
                display = ":%d" % n
                break
        if display is None:
            print("real_window_test: skipped, no free X display")
            return SKIP
        env["DISPLAY"] = display
        procs.append(subprocess.Popen(["Xvfb", display, "-screen", "0", "1600x1000x24", "-nolisten", "tcp"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        time.sleep(1.5)
        procs.append(subprocess.Popen(["openbox"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        time.sleep(1.0)
        demo = work / "demo"
        run([str(build / "app" / "reefsearch"), "demo", str(demo)], env)
        project = demo / "demo.reef"
        studio = str(build / "app" / "reefsearch-studio")

        def key(*keys):
            for k in keys:
                run(["xdotool", "key", "--clearmodifiers", k], env)
                time.sleep(0.6)

        def shot(name):
            run(["import", "-window", "root", str(out / name)], env)

        def click(x, y, ctrl=False):
            # Window at (0, 0), 1600 x 1000: coordinates are the screen's.
            cmd = ["xdotool", "mousemove", str(x), str(y)]
            cmd += ["keydown", "ctrl", "click", "1", "keyup", "ctrl"] if ctrl else ["click", "1"]
            run(cmd, env)
            time.sleep(0.5)

        def drag(x0, y0, x1, y1, while_over=None, steps=12):
            run(["xdotool", "mousemove", str(x0), str(y0), "mousedown", "1"], env)
            time.sleep(0.3)
            for i in range(1, steps + 1):
                x = x0 + (x1 - x0) * i // steps
                y = y0 + (y1 - y0) * i // steps
                run(["xdotool", "mousemove", str(x), str(y)], env)
                time.sleep(0.08)
            time.sleep(0.4)
            if while_over:
                shot(while_over)  # the target lit, before the drop
            run(["xdotool", "mouseup", "1"], env)
            time.sleep(0.8)

        # First window.
        app = subprocess.Popen([studio, str(project), "--tab", "workbench"], env=env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
        procs.append(app)
        win = wait_window(env, "demo.reef")  # the title names the project once it is open
        time.sleep(1.0)
        # A first run opens on most of the screen (90% of 1600 x 1000), not a small default window.
        geometry = run(["xdotool", "getwindowgeometry", win], env).stdout
        first_size = [int(v) for v in geometry.split("Geometry:")[1].split()[0].split("x")]
        shot("window_first_run.png")
        run(["xdotool", "windowsize", win, "1600", "1000"], env)
        run(["xdotool", "windowmove", win, "0", "0"], env)
        time.sleep(1.5)
        run(["xdotool", "windowactivate", "--sync", win], env)
        # The first tile of the overview: 60 px in, below the tool bar (a 1600 x 1000 window at 0, 0).
        click(60, 160)
        time.sleep(0.5)
        key("c")
        run(["xdotool", "type", "--delay", "60", "coral"], env)
        key("Return")
        time.sleep(0.5)
        key("1", "Return")          # label the first cluster, reviewed, go to the next
        key("shift+Right", "m")     # the next two tiles merged
        shot("window_after_merge.png")
        key("ctrl+z", "ctrl+shift+z", "ctrl+minus")
        shot("window_zoomed_out.png")
        # A second class; then the "most similar" sort puts the selected (merged) cluster first and
        # the clusters most like it after it (96 px tiles: columns at x 67, 189, 311, rows at y 173,
        # 319): the next two are labelled with one key.
        key("c")
        run(["xdotool", "type", "--delay", "60", "sand"], env)
        key("Return")
        click(735, 67)              # the sort drop-down
        key("End", "Return")        # its last entry: Most similar to the selected
        shot("window_most_similar.png")
        click(189, 173, ctrl=True)
        click(311, 173, ctrl=True)
        key("2")
        shot("window_labelled_by_similarity.png")
        # Split the first tile of the second row through its preview (2 groups, Split).
        click(67, 319)
        key("s", "Return")
        time.sleep(2.0)
        shot("window_split_preview.png")
        key("Return")
        # One sequence of the selection (the first in the sequence pane) to a new cluster.
        click(899, 184)  # the sequence pane (right of the overview, which has most of the width)
        key("n")
        shot("window_after_move.png")
        # Drag the first sequence of the pane (the new cluster is selected with the old one) onto the
        # first tile of the overview, in small steps as a hand would, so the tile lights up.
        drag(899, 184, 67, 173, while_over="window_dragging.png")
        shot("window_after_drag.png")
        # A page of class suggestions, confirmed once every tile is drawn. Tiles marked "?" (no existing
        # class fits) start without a class: a click on the first tile (the dialog is centred on the
        # window) gives it one, so the page labels at least that cluster.
        key("g")
        time.sleep(3.0)
        shot("window_suggestions.png")
        click(525, 334)
        shot("window_suggestions_clicked.png")
        key("Return")
        time.sleep(1.0)
        shot("window_after_session.png")
        key("ctrl+q")
        app.wait(timeout=30)
        # The project file, read by another program.
        db = sqlite3.connect(str(project))
        classes = db.execute("SELECT id, name FROM classes").fetchall()
        labelled = db.execute("SELECT count(*) FROM clusters c JOIN clusterings g ON g.id = c.clustering_id AND "
                              "g.is_current = 1 WHERE c.class_id IS NOT NULL").fetchone()[0]
        reviewed = db.execute("SELECT count(*) FROM clusters c JOIN clusterings g ON g.id = c.clustering_id AND "
                              "g.is_current = 1 WHERE c.reviewed = 1").fetchone()[0]
        merges = db.execute("SELECT count(*) FROM journal WHERE kind = 'merge' AND undone = 0").fetchone()[0]
        kinds = [r[0] for r in db.execute("SELECT kind FROM journal ORDER BY id")]
        clusters = db.execute("SELECT count(*) FROM clusters c JOIN clusterings g ON g.id = c.clustering_id AND "
                              "g.is_current = 1").fetchone()[0]
        db.close()
        print("classes %s, labelled clusters %d, reviewed %d, merges %d, clusters %d, journal %s"
              % (classes, labelled, reviewed, merges, clusters, kinds))
        failures = []
        if first_size[0] < 1300 or first_size[1] < 800:
            failures.append("the first window is %dx%d, not most of the 1600x1000 screen" % tuple(first_size))
        if [c[1] for c in classes] != ["coral", "sand"]:
            failures.append("the classes 'coral' and 'sand' typed in the dialog are not the project's classes")
        if labelled < 4:
            failures.append("at least 4 labelled clusters expected (1 + 2 by similarity + a suggestions page), %d found"
                            % labelled)
        if "split" not in kinds:
            failures.append("no 'split' in the journal: %s" % kinds)
        if kinds.count("move") != 2:
            failures.append("two moves expected (N, then the drag back onto a tile): %s" % kinds)
        if kinds.count("assign") < 3:
            failures.append("three labelling edits expected (1, 2 on the similar pair, the suggestions page): %s" % kinds)
        if reviewed != 1:
            failures.append("one cluster reviewed expected, %d found" % reviewed)
        if merges != 1:
            failures.append("one merge (redone after its undo) expected, %d found" % merges)
        # 122 - 1 merge + 1 split + 1 new by N = 123, less one when the dragged sequence was the one N
        # moved (its cluster emptied and removed): which sequence the pane lists first depends on its
        # width.
        if clusters not in (122, 123):
            failures.append("122 or 123 clusters expected (122 - 1 merge + 1 split + 1 new by N, - 1 if the drag "
                            "emptied N's cluster), %d found" % clusters)
        # Reopened: the same state, and the tile size chosen in the first window is remembered.
        conf = list((work / "config").rglob("*.conf"))
        remembered = any("tileSide=96" in p.read_text(errors="replace") for p in conf)
        if not remembered:
            failures.append("the tile size (Ctrl+- from 128 to 96) was not remembered: %s" % [str(p) for p in conf])
        app = subprocess.Popen([studio, str(project), "--tab", "workbench"], env=env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
        procs.append(app)
        win = wait_window(env, "demo.reef")
        time.sleep(2.0)
        shot("window_reopened.png")
        run(["xdotool", "windowactivate", "--sync", win], env)
        key("ctrl+q")
        app.wait(timeout=30)
        db = sqlite3.connect(str(project))
        again = db.execute("SELECT count(*) FROM journal").fetchone()[0]
        db.close()
        if again != len(kinds):
            failures.append("reopening changed the journal (%d -> %d entries)" % (len(kinds), again))
        for f in failures:
            print("FAIL: " + f)
        print("real_window_test: %s; screenshots in %s" % ("failed" if failures else "passed", out))
        return 1 if failures else 0
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
