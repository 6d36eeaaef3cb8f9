#!/usr/bin/env python3
"""A minimal FMI 3.0 co-simulation master in plain ctypes, standard library only (Python >= 3.7),
for checking an exported FMU on another system (tools/old_glibc_check.sh runs it in a Debian 11
root, glibc 2.31): unpacks the FMU, loads binaries/x86_64-linux/<id>.so, instantiates it with its
resources folder and instantiation token, drives stroke_m and stroke_velocity_mps with a 5 mm /
2 Hz sine (set at each communication point, as FMPy does) for 0.5 s at 0.1 ms, and writes
`time_s,force_n` per communication point (floats in full precision) to OUT.csv.

Usage: fmi3_ctypes_drive.py FILE.fmu OUT.csv       Exit status 0 when every call returned fmi3OK.
"""
import ctypes as C
import math
import os
import re
import sys
import tempfile
import zipfile


def main():
    fmu, out = sys.argv[1], sys.argv[2]
    d = tempfile.mkdtemp()
    zipfile.ZipFile(fmu).extractall(d)
    md = open(os.path.join(d, "modelDescription.xml")).read()
    token = re.search(r'instantiationToken="([^"]+)"', md).group(1)
    ident = re.search(r'<CoSimulation modelIdentifier="([^"]+)"', md).group(1)
    lib = C.CDLL(os.path.join(d, "binaries", "x86_64-linux", ident + ".so"))
    LOG = C.CFUNCTYPE(None, C.c_void_p, C.c_int, C.c_char_p, C.c_char_p)
    log = LOG(lambda env, status, category, message: print("FMU log:", status, message.decode()))
    B, D, VR = C.c_bool, C.c_double, C.c_uint32
    lib.fmi3InstantiateCoSimulation.restype = C.c_void_p
    lib.fmi3InstantiateCoSimulation.argtypes = [
        C.c_char_p, C.c_char_p, C.c_char_p, B, B, B, B, C.c_void_p, C.c_size_t, C.c_void_p, LOG, C.c_void_p]
    lib.fmi3EnterInitializationMode.argtypes = [C.c_void_p, B, D, D, B, D]
    lib.fmi3ExitInitializationMode.argtypes = [C.c_void_p]
    lib.fmi3SetFloat64.argtypes = [C.c_void_p, C.POINTER(VR), C.c_size_t, C.POINTER(D), C.c_size_t]
    lib.fmi3GetFloat64.argtypes = lib.fmi3SetFloat64.argtypes
    lib.fmi3DoStep.argtypes = [C.c_void_p, D, D, B, C.POINTER(B), C.POINTER(B), C.POINTER(B), C.POINTER(D)]
    lib.fmi3FreeInstance.argtypes = [C.c_void_p]
    resources = (os.path.join(d, "resources") + os.sep).encode()
    inst = lib.fmi3InstantiateCoSimulation(
        b"check", token.encode(), resources, False, False, False, False, None, 0, None, log, None)
    if not inst:
        print(f"{fmu}: fmi3InstantiateCoSimulation returned null")
        return 1
    amplitude, freq, h, n = 5e-3, 2.0, 1e-4, 5000
    w = 2 * math.pi * freq
    vr_in, vr_force = (VR * 2)(0, 1), (VR * 1)(2)

    def set_inputs(t):
        values = (D * 2)(amplitude * math.sin(w * t), amplitude * w * math.cos(w * t))
        assert lib.fmi3SetFloat64(inst, vr_in, 2, values, 2) == 0

    def force():
        v = (D * 1)()
        assert lib.fmi3GetFloat64(inst, vr_force, 1, v, 1) == 0
        return v[0]

    assert lib.fmi3EnterInitializationMode(inst, False, 0.0, 0.0, False, 0.0) == 0
    set_inputs(0.0)
    assert lib.fmi3ExitInitializationMode(inst) == 0
    rows = [(0.0, force())]
    event, terminate, early, last = B(), B(), B(), D()
    for k in range(n):
        set_inputs(k * h)
        assert lib.fmi3DoStep(inst, k * h, h, True, event, terminate, early, last) == 0
        assert not (event.value or terminate.value or early.value) and last.value == k * h + h
        rows.append(((k + 1) * h, force()))
    lib.fmi3FreeInstance(inst)
    with open(out, "w") as f:
        f.write("time_s,force_n\n")
        for t, F in rows:
            f.write(f"{t!r},{F!r}\n")
    print(f"{fmu}: {os.confstr('CS_GNU_LIBC_VERSION')}: {n} steps, max |force| {max(abs(F) for _, F in rows):.6g} N -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
