#!/usr/bin/env python3
"""A yawdamp yaw damper in Python: the C800 Maxwell damper served over iceoryx2.

Runs as the `external` damper of any position. The orchestrator starts it with
`--run-id ID --position POS --iox-prefix PREFIX` appended to the scenario's `command`; started
by hand (a scenario `external` damper without `command`), give the same three options. The
protocol is in docs/protocol.md; this file is the reference implementation outside Rust.

    python3 damper.py --run-id r1 --position front-left --iox-prefix yawdamp_ \
        [--config-json '{"model":"c800"}'] [--idle-timeout-s 600]
"""

import argparse
import ctypes
import json
import os
import sys
import time

import iceoryx2 as iox

import wire
from maxwell import Maxwell, params_from_config

DEFAULT_CONFIG = '{"model":"c800"}'


class Handler:
    """The damper protocol state machine (the Python twin of `damper_proc::participant`)."""

    def __init__(self, config_json: str, faults: dict):
        config = json.loads(config_json)
        self.model = Maxwell(params_from_config(config))
        self.implementation = f"python-{config['model']}"
        # The digest is over the configuration JSON as this participant received it; the Rust
        # damper digests serde's canonical form, which `{"model":"c800"}` already is.
        self.digest = wire.fnv1a64(config_json.encode("utf-8"))
        self.next_step = None
        self.faults = faults

    def _reply(self, cmd, t_ns: int, force_n: float = 0.0, piston_stroke_m: float = 0.0) -> wire.DamperReply:
        r = wire.DamperReply()
        r.kind = cmd.kind
        r.status = wire.STATUS_OK
        r.step = cmd.step
        r.t_ns = t_ns
        r.schema_version = self.faults.get("schema-version", wire.SCHEMA_VERSION)
        r.param_digest = self.digest
        wire.put_str(r.implementation, self.implementation)
        r.signals.force_n = force_n
        r.signals.piston_stroke_m = piston_stroke_m
        return r

    def _error(self, cmd, message: str) -> wire.DamperReply:
        r = self._reply(cmd, cmd.t_ns)
        r.status = wire.STATUS_ERROR
        r.param_digest = 0
        wire.put_str(r.message, message)
        return r

    def handle(self, cmd: wire.DamperCommand):
        """One command in, one reply out; the flag says the participant must stop after it."""
        if cmd.schema_version != wire.SCHEMA_VERSION:
            return self._error(cmd, f"schema version {cmd.schema_version} received, {wire.SCHEMA_VERSION} spoken here"), True
        if cmd.kind == wire.HELLO:
            return self._reply(cmd, cmd.t_ns), False
        if cmd.kind == wire.INITIALIZE:
            f, xp = self.model.initialize(cmd.stroke_start_m, cmd.velocity_start_m_per_s)
            self.next_step = cmd.step
            return self._reply(cmd, cmd.t_ns, f, xp), False
        if cmd.kind == wire.STEP:
            if self.next_step != cmd.step:
                return self._error(cmd, f"step {cmd.step} received, expected {self.next_step}"), True
            if not cmd.dt_ns > 0:
                return self._error(cmd, f"dt_ns = {cmd.dt_ns} must be > 0"), True
            if self.faults.get("die-at-step") == cmd.step:
                print(f"damper.py: injected fault: dying at step {cmd.step}", file=sys.stderr, flush=True)
                os._exit(3)
            f, xp = self.model.step(cmd.stroke_start_m, cmd.stroke_end_m, cmd.velocity_start_m_per_s,
                                    cmd.velocity_end_m_per_s, cmd.dt_ns * 1e-9)
            self.next_step = cmd.step + 1
            r = self._reply(cmd, cmd.t_ns + cmd.dt_ns, f, xp)
            if cmd.flags & wire.FLAG_JACOBIAN:
                k, c = self.model.jacobian(cmd.dt_ns * 1e-9)
                r.signals.dforce_dstroke_n_per_m = k
                r.signals.dforce_dvelocity_ns_per_m = c
            if self.faults.get("wrong-step") == cmd.step:
                r.step = cmd.step + 1
            return r, False
        if cmd.kind == wire.STOP:
            return self._reply(cmd, cmd.t_ns), True
        return self._error(cmd, f"unknown command kind {cmd.kind}"), True


def open_port_factory(node, run_id: str, position: str, direction: str, payload):
    """One of the position's two services, with the QoS every yawdamp process uses."""
    name = iox.ServiceName.new(wire.service_name(run_id, position, direction))
    return (
        node.service_builder(name)
        .publish_subscribe(payload)
        .max_publishers(1)
        .max_subscribers(1)
        .history_size(0)
        .subscriber_max_buffer_size(4)
        .open_or_create()
    )


class OrchestratorWatch:
    """Tells when the orchestrator is gone: the parent process changed (we were spawned by it),
    or the command service's other node, once seen alive, is dead or has left."""

    def __init__(self, node, cmd_service):
        self.parent = os.getppid()
        self.node_id = node.id
        self.cmd_service = cmd_service
        self.seen_peer = False
        self.next_check = 0.0

    def _peer_alive(self) -> bool:
        for state in self.cmd_service.nodes:
            if isinstance(state, iox.NodeState.Alive) and state[0].id != self.node_id:
                return True
        return False

    def gone(self) -> str:
        """'' while the orchestrator lives, else why it is considered gone."""
        if os.getppid() != self.parent:
            return f"the parent process (pid {self.parent}) is gone"
        now = time.monotonic()
        if now < self.next_check:
            return ""
        self.next_check = now + 0.2
        alive = self._peer_alive()
        if alive:
            self.seen_peer = True
        elif self.seen_peer:
            return "the orchestrator's iceoryx2 node is dead or gone"
        return ""


def serve(sub, pub, handler: Handler, watch: OrchestratorWatch, idle_timeout_s: float) -> int:
    """Receive a command, reply, repeat; yield-poll first, then sleep (20 us doubling to 1 ms)."""
    spins, max_spins = 0, 2000
    sleep_s = 20e-6
    last = time.monotonic()
    rx_seq, tx_seq = 0, 0
    integrity = os.environ.get("YAWDAMP_NO_INTEGRITY") != "1"  # transport::NO_INTEGRITY_ENV
    while True:
        sample = sub.receive()
        if sample is not None:
            cmd = wire.DamperCommand.from_buffer_copy(sample.payload().contents)
            del sample  # release the shared-memory sample before replying
            watch.seen_peer = True  # only the orchestrator sends commands
            # Integrity (docs/protocol.md): a corrupt command ends this participant.
            if integrity and (not wire.intact(cmd) or cmd.seq != rx_seq):
                what = "checksum mismatch" if not wire.intact(cmd) else f"sequence number {cmd.seq} where {rx_seq} was expected"
                print(f"python damper: a command is corrupt: {what} (step {cmd.step}); something wrote into the run's shared memory", file=sys.stderr)
                return 1
            rx_seq += 1
            reply, stop = handler.handle(cmd)
            if integrity:
                wire.seal(reply, tx_seq)
                tx_seq += 1
            pub.send_copy(reply)
            if stop:
                return 0
            spins, sleep_s, last = 0, 20e-6, time.monotonic()
            continue
        if spins < max_spins:
            spins += 1
            os.sched_yield()
            if spins % 256:
                continue
        else:
            time.sleep(sleep_s)
            sleep_s = min(sleep_s * 2.0, 1e-3)
        why = watch.gone()
        if why:
            print(f"damper.py: {why}; exiting", file=sys.stderr)
            return 1
        if time.monotonic() - last > idle_timeout_s:
            print(f"damper.py: no command for {idle_timeout_s} s; exiting", file=sys.stderr)
            return 1


class OtherLayoutCommand(ctypes.Structure):
    """Test hook: a command of another wire layout under the same type name (one more field)."""

    _fields_ = wire.DamperCommand._fields_ + [("extra_m", ctypes.c_double)]

    @staticmethod
    def type_name() -> str:
        return wire.DamperCommand.type_name()


def parse_faults(specs) -> dict:
    """Test hooks `--fault KIND[:N]`: never-attach, other-layout, wrong-step:N, schema-version:V,
    die-at-step:N."""
    faults = {}
    for spec in specs or []:
        kind, _, arg = spec.partition(":")
        if kind in ("never-attach", "other-layout"):
            faults[kind] = True
        elif kind in ("wrong-step", "schema-version", "die-at-step") and arg.isdigit():
            faults[kind] = int(arg)
        else:
            raise ValueError(f"--fault {spec}: unknown fault")
    return faults


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Serves the C800 Maxwell yaw damper (Python) to the yawdamp orchestrator over iceoryx2")
    ap.add_argument("--run-id", required=True)
    ap.add_argument("--position", required=True, help="participant name: front-left, front-right, rear-left or rear-right")
    ap.add_argument("--iox-prefix", default=wire.DEFAULT_PREFIX, help="iceoryx2 file prefix of the run")
    ap.add_argument("--config-json", default=DEFAULT_CONFIG, help='damper configuration, default {"model":"c800"}')
    ap.add_argument("--idle-timeout-s", type=float, default=600.0, help="exit when no command came for this long, s")
    ap.add_argument("--fault", action="append", help=argparse.SUPPRESS)
    ap.add_argument("--print-layout", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.print_layout:
        print(json.dumps(wire.layout()))
        return 0
    try:
        faults = parse_faults(args.fault)
        handler = Handler(args.config_json, faults)
    except (ValueError, KeyError, json.JSONDecodeError) as e:
        print(f"damper.py: --config-json: {e}", file=sys.stderr)
        return 2
    if faults.get("never-attach"):
        # Never opens a port: the orchestrator must give up after attach_timeout_s.
        parent = os.getppid()
        t0 = time.monotonic()
        while os.getppid() == parent and time.monotonic() - t0 < args.idle_timeout_s:
            time.sleep(0.05)
        return 1

    iox.set_log_level_from_env_or(iox.LogLevel.Warn)
    try:
        config = iox.config.default()
        config.global_cfg.prefix = iox.FileName.new(args.iox_prefix)
        node = (
            iox.NodeBuilder.new()
            .name(iox.NodeName.new(f"yawdamp-{args.run_id}-{args.position}"))
            .config(config)
            .signal_handling_mode(iox.SignalHandlingMode.Disabled)
            .create(iox.ServiceType.Ipc)
        )
        cmd_type = OtherLayoutCommand if faults.get("other-layout") else wire.DamperCommand
        cmd_service = open_port_factory(node, args.run_id, args.position, "cmd", cmd_type)
        reply_service = open_port_factory(node, args.run_id, args.position, "reply", wire.DamperReply)
        sub = cmd_service.subscriber_builder().create()
        pub = reply_service.publisher_builder().create()
    except Exception as e:  # iceoryx2 reports every failure as its own exception type
        # IncompatibleTypes here means the orchestrator speaks another wire layout.
        print(f"damper.py: cannot open the services of {wire.service_name(args.run_id, args.position, 'cmd')[:-4]}: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    try:
        return serve(sub, pub, handler, OrchestratorWatch(node, cmd_service), args.idle_timeout_s)
    finally:
        # Ports before services before the node: nothing of this run is left in shared memory.
        sub.delete()
        pub.delete()
        del cmd_service, reply_service
        del node


if __name__ == "__main__":
    sys.exit(main())
