"""A user's pair is generated in a child process: their controller module is imported, their law
run and their arm file read there, never in the process that asked for the pair.

    python -m aerialmanip_cg.generation REQUEST.json

A controller module is Python, and Python can end the process that imports it (os._exit), print
into a command's --json output, or leave the interpreter in any state. In a child it can only fail:
the child writes its reply (REQUEST's "reply" file) when it has written the C, or the reason it
could not; whatever the module prints goes to the child's stderr, which the parent relays to its
own stderr; a child that ends without a reply is named by how it ended. The parent compiles the C
(aerialmanip_cg/pairs.py) or moves the firmware units into place (aerialmanip_cg/firmware.py).
"""

import dataclasses
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

from aerialmanip_cg.pairs import PairError, Source


def _source(s: Source) -> dict:
    return {"kind": s.kind, "name": s.name, "path": None if s.path is None else str(s.path), "text": s.text,
            "options": s.options}  # fmt: skip


def _tuples(v):
    """JSON's lists back into the tuples a Source's options hold."""
    return tuple(_tuples(x) for x in v) if isinstance(v, list) else v


def _unsource(d: dict) -> Source:
    options = tuple((k, _tuples(v)) for k, v in d["options"])
    return Source(d["kind"], d["name"], None if d["path"] is None else Path(d["path"]), d["text"], options)


def generate(what: str, arm: Source, controller: Source, out: Path, announce: str = "", **options) -> dict:
    """Write the C of `what` ("pair": a piece of the pair, options piece, jobs and sources;
    "firmware": its units, options first, sources and defaults) into the folder out, in a child
    process, which says `announce` on stderr once the user's files are read and checked; returns
    the child's reply. PairError says why it could not. What the child writes on stderr is relayed
    line by line as it comes."""
    out.mkdir(parents=True, exist_ok=True)
    request, reply = out / "request.json", out / "reply.json"
    request.write_text(
        json.dumps(
            {"what": what, "arm": _source(arm), "controller": _source(controller), "out": str(out),
             "reply": str(reply), "announce": announce, **options}  # fmt: skip
        )
    )
    command = [sys.executable, "-m", "aerialmanip_cg.generation", str(request)]
    try:
        with subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) as child:
            try:
                for line in child.stderr:
                    sys.stderr.write(line)
                    sys.stderr.flush()
                returncode = child.wait()
            except BaseException:
                child.kill()
                raise
    finally:
        request.unlink(missing_ok=True)
    try:
        answer = json.loads(reply.read_text())
    except (OSError, ValueError):
        answer = None
    finally:
        reply.unlink(missing_ok=True)
    if answer is None:
        how = (
            f"was killed by {signal.Signals(-returncode).name}"
            if returncode < 0
            else f"exited with status {returncode}"
        )
        raise PairError(
            f"{controller.label}: generating the pair with arm '{arm.name}' {how} before it finished (does the "
            "controller module call os._exit or end the process?)"
        )
    if "error" in answer:
        raise PairError(answer["error"])
    return answer


def _run(request: dict) -> dict:
    """What the child does: the C of the request, and the reply."""
    from aerialmanip_cg import pairs

    codegen = pairs.require_codegen()
    arm, controller = _unsource(request["arm"]), _unsource(request["controller"])
    known = request.get("known")
    if known is not None:  # another piece's build read the arm's file: its reading, from the cache's record
        from derive.arms import ArmDescription

        description = ArmDescription(**{k: _tuples(v) for k, v in known["description"].items()})
        described = known["described"]
    else:
        description, described = pairs.arm_description(arm)
    law = pairs.controller_of(controller)
    if request["announce"]:
        print(request["announce"], file=sys.stderr, flush=True)
    out = Path(request["out"])
    sources = tuple(request["sources"])
    try:
        if request["what"] == "pair":
            codegen.write_standalone(description, law, out, request["jobs"], sources, request["piece"])
            return {"described": described, "description": dataclasses.asdict(description)}
        from derive.firmware import UnitDefaults, params_fields

        d = request["defaults"]
        values = {n: d["values"][n] for n in params_fields(law)}
        defaults = UnitDefaults(d["source"], d["sha256"], d["saturation"], values)
        target = codegen.Target(description, law, *request["first"], user_sources=sources)
        codegen.write_pair_units(target, defaults, out)
        return {}
    except (ValueError, TypeError, RuntimeError, KeyError) as exc:
        raise PairError(f"{controller.label}: generating the pair with arm '{arm.name}' failed: {exc}") from None


def main(argv: list[str]) -> int:
    # The user's module prints to stdout: into this process's stderr, which the parent relays.
    os.dup2(2, 1)
    request = json.loads(Path(argv[0]).read_text())
    try:
        answer = _run(request)
    except PairError as exc:
        answer = {"error": str(exc)}
    except KeyboardInterrupt:
        return 130
    except Exception as exc:  # noqa: BLE001 - the derivation's own failure: one line, and whose fault it is
        answer = {
            "error": f"generating arm '{request['arm']['name']}' x controller '{request['controller']['name']}' "
            f"failed in the toolkit's own derivation ({type(exc).__name__}: {exc}): please report it"
        }
    reply = Path(request["reply"])
    tmp = reply.with_suffix(".tmp")
    tmp.write_text(json.dumps(answer))
    os.replace(tmp, reply)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
