"""Unit tests of the Python damper (run: python3 -m unittest discover -s examples/python_damper).

Closed-form checks of the model, the same ones `damper-proc/src/maxwell.rs` makes of the Rust
model; the end-to-end equality with the Rust damper is `tests/tests/e2e/external.rs`."""

import math
import unittest

import wire
from damper import Handler
from maxwell import Maxwell, MaxwellParams, hermite_stroke, params_from_config


class Wire(unittest.TestCase):
    def test_fnv1a64_matches_the_published_test_vectors(self):
        # Fowler/Noll/Vo FNV-1a 64 test suite, as in schemas::tests.
        self.assertEqual(wire.fnv1a64(b""), 0xCBF29CE484222325)
        self.assertEqual(wire.fnv1a64(b"a"), 0xAF63DC4C8601EC8C)
        self.assertEqual(wire.fnv1a64(b"foobar"), 0x85944171F73967E8)

    def test_fixed_strings_round_trip_and_truncate_on_char_boundaries(self):
        r = wire.DamperReply()
        wire.put_str(r.implementation, "python-c800")
        self.assertEqual(wire.get_str(r.implementation), "python-c800")
        wire.put_str(r.implementation, "é" * 40)  # 80 bytes into 64: cut to 32 characters
        self.assertEqual(wire.get_str(r.implementation), "é" * 32)


class Model(unittest.TestCase):
    def test_hermite_interpolation_reproduces_a_cubic_exactly(self):
        x = lambda t: 1.0 + 2.0 * t - t * t + 0.5 * t ** 3
        v = lambda t: 2.0 - 2.0 * t + 1.5 * t * t
        dt = 0.2
        for k in range(11):
            s = k / 10
            self.assertAlmostEqual(hermite_stroke(x(0), x(dt), v(0), v(dt), s, dt), x(s * dt), delta=1e-14)

    def test_steady_force_follows_the_blowoff_curve(self):
        # Constant 0.1 m/s, past blow-off (16 kN at 0.02 m/s): F = 16 kN + 15 kN*s/m * 0.08 m/s.
        d = Maxwell(MaxwellParams.preset(800e3))
        d.initialize(0.0, 0.0)
        dt, v = 1e-3, 0.1
        for n in range(2000):
            x0 = v * n * dt
            f, _ = d.step(x0, x0 + v * dt, v, v, dt)
        self.assertAlmostEqual(f / (16e3 + 15e3 * (v - 16e3 / 800e3)), 1.0, delta=1e-6)

    def test_maxwell_matches_closed_form_dynamic_stiffness_and_damping(self):
        # Below blow-off, K* = k i w c / (k + i w c): K' = k (wc)^2/(k^2+(wc)^2), c_eq = c k^2/(k^2+(wc)^2).
        p = MaxwellParams.preset(400e3)
        k, c = p.series_stiffness_n_per_m, p.damping_ns_per_m
        for f_hz in (2.0, 10.0):
            w, amp, steps, cycles = 2 * math.pi * f_hz, 0.2e-3, 2000, 6
            dt = 1.0 / (f_hz * steps)
            d = Maxwell(p)
            d.initialize(0.0, amp * w)
            a = b = 0.0
            for n in range(cycles * steps):
                t0, t1 = n * dt, (n + 1) * dt
                force, _ = d.step(amp * math.sin(w * t0), amp * math.sin(w * t1), amp * w * math.cos(w * t0), amp * w * math.cos(w * t1), dt)
                if n >= (cycles - 1) * steps:
                    a += force * math.sin(w * t1) * dt
                    b += force * math.cos(w * t1) * dt
            k_dyn = 2 * a * f_hz / amp
            c_dyn = 2 * b * f_hz / (amp * w)
            self.assertAlmostEqual(k_dyn / (k * (w * c) ** 2 / (k * k + (w * c) ** 2)), 1.0, delta=2e-3)
            self.assertAlmostEqual(c_dyn / (c * k * k / (k * k + (w * c) ** 2)), 1.0, delta=2e-3)

    def test_bad_configurations_are_named(self):
        with self.assertRaisesRegex(ValueError, "c900"):
            params_from_config({"model": "c900"})
        with self.assertRaisesRegex(ValueError, "dampng_ns_per_m"):
            params_from_config({"model": "maxwell", "dampng_ns_per_m": 3e5})
        with self.assertRaisesRegex(ValueError, "damping_ns_per_m = -5"):
            params_from_config({"model": "maxwell", "damping_ns_per_m": -5.0})
        self.assertEqual(params_from_config({"model": "maxwell", "damping_ns_per_m": 3e5}).blowoff_force_n, 16e3)


class Protocol(unittest.TestCase):
    def cmd(self, kind, step=0, schema=wire.SCHEMA_VERSION):
        c = wire.DamperCommand()
        c.kind, c.step, c.schema_version, c.t_ns, c.dt_ns = kind, step, schema, step * 1_000_000, 1_000_000
        return c

    def test_hello_initialize_step_stop_in_order(self):
        h = Handler('{"model":"c800"}', {})
        r, stop = h.handle(self.cmd(wire.HELLO))
        self.assertEqual((r.kind, r.status, r.schema_version, stop), (wire.HELLO, wire.STATUS_OK, wire.SCHEMA_VERSION, False))
        self.assertEqual(wire.get_str(r.implementation), "python-c800")
        h.handle(self.cmd(wire.INITIALIZE))
        r, stop = h.handle(self.cmd(wire.STEP, 0))
        self.assertEqual((r.step, r.t_ns, r.status, stop), (0, 1_000_000, wire.STATUS_OK, False))
        r, stop = h.handle(self.cmd(wire.STOP, 1))
        self.assertTrue(stop)

    def test_sealed_messages_are_intact_and_any_flipped_byte_is_detected(self):
        # Against the definition in docs/protocol.md, evaluated here byte by byte.
        r = Handler('{"model":"c800"}', {}).handle(self.cmd(wire.HELLO))[0]
        wire.seal(r, 5)
        raw = bytes(r)
        body = raw[:-8]
        lanes = [0xCBF29CE484222325] * 4
        for i in range(len(body) // 8):
            w = int.from_bytes(body[8 * i : 8 * i + 8], "little")
            lanes[i % 4] = ((lanes[i % 4] ^ w) * 1099511628211) % 2**64
        h = 0xCBF29CE484222325
        for lane in lanes:
            h = ((h ^ lane) * 1099511628211) % 2**64
        self.assertEqual((r.seq, r.checksum), (5, h))
        self.assertTrue(wire.intact(r))
        for i in range(len(raw)):
            bad = bytearray(raw)
            bad[i] ^= 1
            self.assertFalse(wire.intact(wire.DamperReply.from_buffer_copy(bytes(bad))), f"byte {i}")

    def test_wrong_step_and_schema_version_are_refused(self):
        h = Handler('{"model":"c800"}', {})
        h.handle(self.cmd(wire.INITIALIZE))
        r, stop = h.handle(self.cmd(wire.STEP, 5))
        self.assertEqual((r.status, stop), (wire.STATUS_ERROR, True))
        self.assertIn("step 5 received, expected 0", wire.get_str(r.message))
        r, stop = Handler('{"model":"c800"}', {}).handle(self.cmd(wire.HELLO, schema=7))
        self.assertEqual((r.status, stop), (wire.STATUS_ERROR, True))
        self.assertIn("schema version 7", wire.get_str(r.message))


if __name__ == "__main__":
    unittest.main()
