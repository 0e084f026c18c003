#!/usr/bin/env python3
"""The project's layering, checked on every include (the layering_test; docs/architecture.md).

Rules:
  1. core/ never includes Qt.
  2. A module of core/ includes only the modules below it (ALLOWED); no engine module includes
     core/project. core/ never includes ui/ or app/.
  3. LibTorch (torch/, ATen/, c10/) is included only by .cpp files, never by a header; in core/,
     only by the sources of the LibTorch plugin (TORCH_PLUGIN_SOURCES, core/train/CMakeLists.txt),
     which no program links (core/util/plugin.h opens it at run time).
  4. ui/ holds no SQL: no prepare()/exec()/queryInt() of a statement, and no connection of its own
     (no Database constructed); widgets read through core/project's typed queries (queries.h) and
     services, and open a project with Project::open.
  5. The CLI (app/cli) and the GUI (ui/) never include each other: both call core/project.
Prints every violation with its file and line; exit 1 when there is one.
"""
import pathlib
import re
import sys

TORCH_PLUGIN_SOURCES = {"core/embed/resnet18_net.cpp", "core/train/triplet_net_torch.cpp"}

ALLOWED = {
    "util": set(),
    "store": {"util"},
    "synth": {"util"},
    "video": {"util"},
    "track": {"util", "video"},
    "cluster": {"util"},
    "embed": {"util"},
    "search": {"embed", "util", "video"},
    "eval": {"embed", "search", "util", "video"},
    "train": {"embed", "eval", "store", "util"},
    "project": {"cluster", "embed", "eval", "search", "store", "synth", "track", "train", "util", "video"},
    # The test bed (the steering simulation through the synthetic world): no robot links it.
    "testbed": {"embed", "search", "synth", "util", "video"},
}
INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]')
SQL_CALL = re.compile(r'\b(prepare|queryInt|queryText|exec)\s*\(\s*"')
OWN_CONNECTION = re.compile(r'\bmake_(unique|shared)<Database>|\bDatabase\s+\w+\s*\(|\bnew\s+Database\b')
SOURCES = (".h", ".hpp", ".cpp", ".cc")


def check(root: pathlib.Path) -> list:
    bad = []
    for path in sorted(root.rglob("*")):
        rel = path.relative_to(root)
        if path.suffix not in SOURCES or not rel.parts or rel.parts[0] not in ("core", "ui", "app"):
            continue
        if any(p.startswith("build") for p in rel.parts):
            continue
        text = path.read_text(encoding="utf-8", errors="replace").splitlines()
        top = rel.parts[0]
        module = rel.parts[1] if top == "core" and len(rel.parts) > 2 else None
        for n, line in enumerate(text, 1):
            where = f"{rel}:{n}"
            if top == "ui" and OWN_CONNECTION.search(line):
                bad.append(f"{where}: a widget opens its own database connection; use Project::open")
            m = INCLUDE.match(line)
            if m:
                inc = m.group(1)
                if top == "core" and re.match(r"Q[A-Za-z]+($|/)|Qt[A-Za-z]*/", inc):
                    bad.append(f"{where}: core/ includes Qt ({inc})")
                if top == "core" and (inc.startswith("ui/") or inc.startswith("app/")):
                    bad.append(f"{where}: core/ includes {inc}")
                if module and inc.startswith("core/"):
                    target = inc.split("/")[1]
                    if target != module and target not in ALLOWED.get(module, set()):
                        bad.append(f"{where}: core/{module} may not include core/{target} ({inc})")
                if re.match(r"(torch|ATen|c10)/", inc) and path.suffix != ".cpp":
                    bad.append(f"{where}: LibTorch in a header ({inc}); keep it in the .cpp")
                elif re.match(r"(torch|ATen|c10)/", inc) and top == "core" and rel.as_posix() not in TORCH_PLUGIN_SOURCES:
                    bad.append(f"{where}: LibTorch outside the plugin's sources ({inc}); programs must not link it")
                if top == "ui" and inc.startswith("app/"):
                    bad.append(f"{where}: the GUI includes the CLI ({inc})")
                if top == "app" and len(rel.parts) > 1 and rel.parts[1] == "cli" and inc.startswith("ui/"):
                    bad.append(f"{where}: the CLI includes the GUI ({inc})")
        if top == "ui":
            whole = "\n".join(text)
            for m in SQL_CALL.finditer(whole):
                n = whole.count("\n", 0, m.start()) + 1
                bad.append(f"{rel}:{n}: SQL in ui/: {text[n - 1].strip()[:100]}")
    return bad


def self_test() -> int:
    """The checker itself: a made-up tree with one violation of each rule must give each."""
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        root = pathlib.Path(d)
        files = {
            "core/train/a.cpp": '#include "core/project/project.h"\n',
            "core/util/b.h": "#include <QString>\n#include <torch/torch.h>\n",
            "core/embed/resnet18_net.cpp": '#include <torch/torch.h>\n#include "core/util/error.h"\n',
            "core/embed/c.cpp": '#include <torch/script.h>\n',
            "ui/w.cpp": 'auto& q = db.prepare(\n    "SELECT 1");\nauto c = std::make_unique<Database>(p);\n#include "app/cli/args.h"\n',
            "app/cli/c.cpp": '#include "ui/workbench.h"\n',
        }
        for name, body in files.items():
            (root / name).parent.mkdir(parents=True, exist_ok=True)
            (root / name).write_text(body)
        bad = check(root)
        want = ["core/train may not include core/project", "core/ includes Qt", "LibTorch in a header", "SQL in ui/",
                "LibTorch outside the plugin's sources",
                "opens its own database connection", "the GUI includes the CLI", "the CLI includes the GUI"]
        missing = [w for w in want if not any(w in b for b in bad)]
        wrong = [b for b in bad if b.startswith("core/embed/resnet18_net.cpp")]
        if missing or wrong or len(bad) != len(want):
            print("self-test failed; found:", *bad, "missing:", *missing, sep="\n  ")
            return 1
    print(f"check_layering self-test: {len(want)} planted violations found, the clean file passes")
    return 0


def main() -> int:
    if sys.argv[1:2] == ["--self-test"]:
        return self_test()
    root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else pathlib.Path(__file__).resolve().parents[2])
    if not (root / "core").is_dir():
        print(f"check_layering: {root} has no core/ folder", file=sys.stderr)
        return 2
    bad = check(root)
    for b in bad:
        print(b)
    print(f"check_layering: {len(bad)} violation(s) in {root}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
