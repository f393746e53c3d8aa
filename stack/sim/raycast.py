"""Closest-hit ray casting in an Embree triangle scene, 16 rays per call, from a compiled loop.

embreex (the Embree wheel the project depends on) traces one ray per ``rtcIntersect1`` call; Embree's
packet entry point ``rtcIntersect16`` traces 16 rays per call in SIMD lanes, 10-15 % less CPU per ray on
the benchmark's worlds (their grazing terrain rays keep traversal, not call overhead, the main cost). This
module builds the scene itself through embreex's bundled ``libembree4`` (same device, same robust scene
flag, same default build quality as embreex's ``TriangleMesh``) and calls the packet entry point from a
numba loop, so each ray gets the triangle and distance Embree's single-ray path gives it, to the bit
(tests/stack/sim/test_raycast.py compares the two on the benchmark's worlds).
"""

from __future__ import annotations

import ctypes
import glob
import os
import weakref

import embreex
import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

# Embree 4 enum values (rtcore_common.h, rtcore_buffer.h, rtcore_geometry.h, rtcore_scene.h)
_FORMAT_UINT3 = 0x5003
_FORMAT_FLOAT3 = 0x9003
_BUFFER_INDEX = 0
_BUFFER_VERTEX = 1
_GEOMETRY_TRIANGLE = 0
_SCENE_FLAG_ROBUST = 1 << 2
_INVALID_ID = 0xFFFFFFFF
#: RTCRayHit16 in 32-bit words: the ray (12 fields x 16 lanes), then the hit (Ng xyz, u, v, primID, geomID,
#: instance ids); the buffer is rounded up generously so that builds with more instance levels fit too.
_PACKET_WORDS = 512
_RAY_TFAR = 8 * 16
_HIT = 12 * 16
_HIT_PRIM = _HIT + 5 * 16
_HIT_GEOM = _HIT + 6 * 16
_HIT_INST = _HIT + 7 * 16


def _load_library() -> ctypes.CDLL:
    """embreex's bundled libembree4 (the one its own scenes use), with the signatures this module calls."""
    libs = os.path.join(os.path.dirname(os.path.dirname(embreex.__file__)), "embreex.libs")
    found = sorted(glob.glob(os.path.join(libs, "libembree4*")))
    if not found:
        raise ImportError(f"no libembree4 in {libs}: the embreex wheel is expected to bundle it")
    lib = ctypes.CDLL(found[0])
    vp, uint, size = ctypes.c_void_p, ctypes.c_uint, ctypes.c_size_t
    signatures = {
        "rtcNewDevice": (vp, [ctypes.c_char_p]),
        "rtcReleaseDevice": (None, [vp]),
        "rtcGetDeviceError": (ctypes.c_int, [vp]),
        "rtcNewScene": (vp, [vp]),
        "rtcSetSceneFlags": (None, [vp, ctypes.c_int]),
        "rtcCommitScene": (None, [vp]),
        "rtcReleaseScene": (None, [vp]),
        "rtcNewGeometry": (vp, [vp, ctypes.c_int]),
        "rtcSetNewGeometryBuffer": (vp, [vp, ctypes.c_int, uint, ctypes.c_int, size, size]),
        "rtcCommitGeometry": (None, [vp]),
        "rtcAttachGeometry": (uint, [vp, vp]),
        "rtcReleaseGeometry": (None, [vp]),
    }
    for name, (res, args) in signatures.items():
        fn = getattr(lib, name)
        fn.restype, fn.argtypes = res, args
    return lib


_LIB = _load_library()
_INTERSECT16 = ctypes.cast(_LIB.rtcIntersect16, ctypes.c_void_p).value


@intrinsic
def _call_void4(typingctx, fn, a, b, c, d):  # noqa: ARG001, PLR0917 - numba's intrinsic signature
    """Call the C function at address ``fn`` with four pointer-sized integer arguments."""
    sig = types.void(fn, a, b, c, d)

    def codegen(context, builder, signature, args):  # noqa: ARG001
        i64 = ir.IntType(64)
        fnty = ir.FunctionType(ir.VoidType(), [i64] * 4)
        builder.call(builder.inttoptr(args[0], fnty.as_pointer()), list(args[1:]))
        return context.get_dummy_value()

    return sig, codegen


def _intersect_loop(  # noqa: PLR0917 - a compiled kernel takes arrays positionally
    fn: int,
    scene: int,
    origins: np.ndarray,
    dirs: np.ndarray,
    tfar: np.ndarray,
    tri: np.ndarray,
    packet: np.ndarray,
    valid: np.ndarray,
) -> None:
    words = packet.view(np.uint32)
    packet_addr = packet.ctypes.data
    valid_addr = valid.ctypes.data
    n = dirs.shape[0]
    step = 1 if origins.shape[0] == n else 0  # one shared origin, or one per ray
    for start in range(0, n, 16):
        m = min(16, n - start)
        for k in range(16):
            if k < m:
                i = start + k
                valid[k] = -1
                packet[k] = origins[i * step, 0]
                packet[16 + k] = origins[i * step, 1]
                packet[32 + k] = origins[i * step, 2]
                packet[48 + k] = 0.0  # tnear
                packet[64 + k] = dirs[i, 0]
                packet[80 + k] = dirs[i, 1]
                packet[96 + k] = dirs[i, 2]
                packet[112 + k] = 0.0  # time
                packet[_RAY_TFAR + k] = tfar[i]
                words[144 + k] = _INVALID_ID  # mask: every geometry
                words[160 + k] = 0  # id
                words[176 + k] = 0  # flags
                words[_HIT_PRIM + k] = _INVALID_ID
                words[_HIT_GEOM + k] = _INVALID_ID
                words[_HIT_INST + k] = _INVALID_ID
            else:
                valid[k] = 0
        _call_void4(fn, valid_addr, scene, packet_addr, 0)
        for k in range(m):
            i = start + k
            if words[_HIT_GEOM + k] == _INVALID_ID:
                tri[i] = -1
            else:
                tri[i] = np.int32(words[_HIT_PRIM + k])
            tfar[i] = packet[_RAY_TFAR + k]


_intersect_loop = numba.njit(cache=True, nogil=True)(_intersect_loop)


def _aligned(n: int, dtype: type, alignment: int = 64) -> np.ndarray:
    """Zeroed (n,) array whose data starts on an ``alignment``-byte boundary (Embree's packet rule)."""
    itemsize = np.dtype(dtype).itemsize
    raw = np.zeros(n + alignment // itemsize, dtype=dtype)
    offset = (-raw.ctypes.data % alignment) // itemsize
    return raw[offset : offset + n]


def _release(lib: ctypes.CDLL, device: int, scene: int) -> None:
    lib.rtcReleaseScene(scene)
    lib.rtcReleaseDevice(device)


class TriangleScene:
    """A committed Embree scene of one triangle mesh (``vertices`` (V, 3) float32, ``faces`` (T, 3) int32);
    triangle ids are row indices of ``faces``. Safe to trace from several threads at once."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray) -> None:
        lib = _LIB
        device = lib.rtcNewDevice(None)
        if not device:
            raise RuntimeError("Embree could not create a device")
        scene = lib.rtcNewScene(device)
        self._finalizer = weakref.finalize(self, _release, lib, device, scene)
        lib.rtcSetSceneFlags(scene, _SCENE_FLAG_ROBUST)
        geometry = lib.rtcNewGeometry(device, _GEOMETRY_TRIANGLE)
        v = np.asarray(vertices, dtype=np.float32)
        f = np.asarray(faces)
        # Embree reads 16 bytes per vertex (the fourth float is padding) and three uint32 per triangle
        vbuf = lib.rtcSetNewGeometryBuffer(geometry, _BUFFER_VERTEX, 0, _FORMAT_FLOAT3, 16, len(v))
        ibuf = lib.rtcSetNewGeometryBuffer(geometry, _BUFFER_INDEX, 0, _FORMAT_UINT3, 12, len(f))
        if not vbuf or not ibuf:
            lib.rtcReleaseGeometry(geometry)
            raise RuntimeError(f"Embree refused the mesh buffers (error {lib.rtcGetDeviceError(device)})")
        vview = np.ctypeslib.as_array((ctypes.c_float * (4 * len(v))).from_address(vbuf)).reshape(-1, 4)
        vview[:, :3] = v
        vview[:, 3] = 0.0
        np.ctypeslib.as_array((ctypes.c_uint32 * (3 * len(f))).from_address(ibuf)).reshape(-1, 3)[:] = f
        lib.rtcCommitGeometry(geometry)
        lib.rtcAttachGeometry(scene, geometry)
        lib.rtcReleaseGeometry(geometry)
        lib.rtcCommitScene(scene)
        error = lib.rtcGetDeviceError(device)
        if error:
            raise RuntimeError(f"Embree failed to build the scene (error {error})")
        self._scene = int(scene)

    def intersect(self, origins: np.ndarray, dirs: np.ndarray, tfar: np.ndarray, tri: np.ndarray) -> None:
        """Closest hits of rays ``origins`` + t ``dirs`` (C-contiguous float32: origins (M, 3) or (1, 3)
        shared, dirs (M, 3)) with t in [0, ``tfar``]: ``tfar`` (M,) float32 becomes the hit distance
        (unchanged on a miss) and ``tri`` (M,) int32 the triangle (-1 = miss), both in place. Releases the
        GIL."""
        if len(origins) not in (1, len(dirs)) or len(tfar) != len(dirs) or len(tri) != len(dirs):
            raise ValueError(f"{len(origins)} origins, {len(tfar)} tfar, {len(tri)} tri for {len(dirs)} rays")
        packet = _aligned(_PACKET_WORDS, np.float32)
        valid = _aligned(16, np.int32)
        _intersect_loop(_INTERSECT16, self._scene, origins, dirs, tfar, tri, packet, valid)
