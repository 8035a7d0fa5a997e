"""``holoflow``: the command line, a thin layer over :mod:`pipeline`.

User mistakes print one line ``holoflow: error: ...`` on stderr and exit 2;
anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import argparse
import json
import sys

from .errors import EXIT_USER, UserError

EPILOG = """\
examples:
  holoflow run workflows/demo.yaml                       compute what is missing, write the exports
  holoflow run workflows/demo.yaml --set depth.steps=64  change a parameter (YAML value, dotted paths ok)
  holoflow run workflows/demo.yaml --executor tcp://127.0.0.1:8786   on a dask.distributed cluster
  holoflow status workflows/demo.yaml                    fresh / missing / partial k/n / stale (why)
  holoflow show depth                                    a node (stage id of the latest run, key or path)
  holoflow show 20261213T183000-ab12cd                   a run
  holoflow export depth disparity out/d.png --select 2,2 --colormap
  holoflow gc --dry-run                                  nodes no current run refers to
  holoflow unlock depth_field/0123456789ab               clear a stale lock
  holoflow device --help                                 the device simulator

Re-running the same command after a crash or Ctrl-C resumes: sealed nodes and
finished tiles are kept, only the rest is computed. Lengths in YAML and --set
accept units: "633 nm", "8 um", "50 mm", "30 deg".
"""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="holoflow", description="Content-addressed, resumable wave-optics pipeline.",
                                epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    store_help = "store folder (default: the workflow's store:, else ./.holoflow)"

    r = sub.add_parser("run", help="run a workflow (resumes an interrupted one)", epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("workflow", help="workflow YAML file")
    r.add_argument("--set", dest="overrides", action="append", default=[], metavar="STAGE.PARAM=VALUE",
                   help="override a parameter (repeatable); VALUE is YAML, e.g. --set scene.grid=[5,5]")
    r.add_argument("--executor", "--scheduler", dest="executor",
                   help="threads (default, one per core), threads:N, sync, or a dask.distributed "
                        "address tcp://host:port")
    r.add_argument("--store", help=store_help)
    r.add_argument("--no-progress", action="store_true", help="no progress bars")

    s = sub.add_parser("status", help="state of each stage's node: fresh / missing / partial / stale")
    s.add_argument("workflow")
    s.add_argument("--set", dest="overrides", action="append", default=[], metavar="STAGE.PARAM=VALUE")
    s.add_argument("--store", help=store_help)

    sh = sub.add_parser("show", help="provenance and arrays of a node, or a run's summary")
    sh.add_argument("ref", metavar="NODE|RUN", help="stage id of the latest run, key (prefix), node path or run id")
    sh.add_argument("--store", help=store_help)

    e = sub.add_parser("export", help="write an array of a node to PNG / TIFF / EXR / PFM / NPY")
    e.add_argument("ref", metavar="NODE")
    e.add_argument("array", metavar="ARRAY")
    e.add_argument("to", metavar="FILE", help="output file; {0}, {1} iterate leading axes")
    e.add_argument("--select", help="leading indices, e.g. 2,2")
    e.add_argument("--part", choices=("intensity", "amplitude", "phase", "real", "imag"), default="intensity")
    e.add_argument("--colormap", action="store_true")
    e.add_argument("--normalize", action="store_true")
    e.add_argument("--bits", type=int, choices=(8, 16))
    e.add_argument("--format", choices=("hci",))
    e.add_argument("--store", help=store_help)

    g = sub.add_parser("gc", help="remove nodes that no current run refers to")
    g.add_argument("--store", help=store_help)
    g.add_argument("--dry-run", action="store_true", help="only list what would be removed")

    u = sub.add_parser("unlock", help="remove a node's lock left by a run that is gone")
    u.add_argument("ref", metavar="NODE")
    u.add_argument("--store", help=store_help)

    sub.add_parser("device", help="device simulator (arguments are passed on; see holoflow device --help)",
                   add_help=False)
    return p


def _device(argv) -> int:
    try:
        from stages.acquire.devices.simulator import main as simulator_main
    except ImportError as exc:
        raise UserError(f"holoflow device needs stages.acquire.devices.simulator, which is not available ({exc})")
    return int(simulator_main(list(argv)) or 0)


def _run(a) -> int:
    from .runner import run

    result = run(a.workflow, store=a.store, overrides=a.overrides, executor=a.executor,
                 progress=False if a.no_progress else None)
    for sid, n in result.record["stages"].items():
        state = n.get("state")
        what = state if state == "cached" or state.startswith("same") else \
            f"{n.get('computed', 0)}/{n.get('tiles', 0)} tiles computed"
        print(f"{sid:<16} {what:<26} {n['key'][:12]}")
    for path in result.record.get("exports", []):
        print(f"wrote {path}")
    print(f"run {result.run_id} done (store {result.store.root})")
    return 0


def _export(a) -> int:
    from .admin import wfmod
    from .export import export_array
    from .store import Store
    from .views import StoredNode

    st = Store(a.store or wfmod.DEFAULT_STORE)
    path = st.find_node(a.ref)
    if not (path / "_SEALED").is_file():
        raise UserError(f"node {a.ref!r} is not complete (not sealed); run its workflow first "
                        f"(`holoflow status WORKFLOW` shows its tiles)")
    node = StoredNode(path)
    if a.array not in node.arrays:
        raise UserError(f"node {a.ref!r} has no array {a.array!r}; its arrays: {', '.join(node.arrays)}")
    try:
        select = [int(i) for i in a.select.split(",")] if a.select else []
    except ValueError:
        raise UserError(f"--select {a.select!r}: write comma-separated integers, e.g. --select 2,2") from None
    exp = {"array": a.array, "to": a.to, "select": select, "part": a.part, "colormap": a.colormap,
           "normalize": a.normalize, "bits": a.bits, "format": a.format}
    for path in export_array(node.arrays[a.array], node.attrs, exp, where="export"):
        print(f"wrote {path}")
    return 0


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if argv and argv[0] == "device":
            return _device(argv[1:])
        a = _parser().parse_args(argv)
        if a.command is None:
            _parser().print_help()
            return EXIT_USER
        if a.command == "run":
            return _run(a)
        from . import admin

        if a.command == "status":
            for row in admin.status(a.workflow, store=a.store, overrides=a.overrides):
                detail = f"  ({row['detail']})" if row["detail"] else ""
                print(f"{row['stage']:<16} {row['state']:<8} {row['key'][:12]}{detail}")
        elif a.command == "show":
            print(json.dumps(admin.show(a.ref, store=a.store), indent=2, default=str))
        elif a.command == "export":
            return _export(a)
        elif a.command == "gc":
            removed = admin.gc(store=a.store, dry_run=a.dry_run)
            verb = "would remove" if a.dry_run else "removed"
            for n in removed:
                print(f"{verb} {n['node']} ({n['bytes']} bytes)")
            print(f"{verb} {len(removed)} node(s), {sum(n['bytes'] for n in removed)} bytes")
        elif a.command == "unlock":
            print(f"removed {admin.unlock(a.ref, store=a.store)}")
        return 0
    except UserError as exc:
        print(f"holoflow: error: {exc}", file=sys.stderr)
        return EXIT_USER
    except KeyboardInterrupt:
        print("holoflow: interrupted; run the same command again to resume", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
