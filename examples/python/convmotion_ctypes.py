"""The C API from Python through ctypes (standard library only; not run in CI).

    python3 examples/python/convmotion_ctypes.py <libconvmotion.so> <model.safetensors>

Streams synthetic frames into a convmotion_stream, forecasts once it is ready, checks the
result against a forecaster over the same seed and exercises the error reporting. Exit 0
when every check passed.
"""
import ctypes
import math
import sys

OK, ERROR_ARGUMENT, ERROR_NOT_READY, ERROR_FAILED = 0, 1, 2, 3


def bind(path):
    lib = ctypes.CDLL(path)
    p, i, sz, f = ctypes.c_void_p, ctypes.c_int, ctypes.c_size_t, ctypes.POINTER(ctypes.c_float)
    signatures = {
        "convmotion_version": (ctypes.c_char_p, []),
        "convmotion_last_error": (ctypes.c_char_p, []),
        "convmotion_model_load": (i, [ctypes.c_char_p, ctypes.POINTER(p)]),
        "convmotion_model_free": (None, [p]),
        "convmotion_model_raw_dim": (i, [p]),
        "convmotion_model_seed_length": (i, [p]),
        "convmotion_model_frame_ms": (i, [p]),
        "convmotion_model_num_classes": (i, [p]),
        "convmotion_model_class_name": (ctypes.c_char_p, [p, i]),
        "convmotion_forecaster_create": (i, [p, i, i, ctypes.POINTER(p)]),
        "convmotion_forecaster_free": (None, [p]),
        "convmotion_forecaster_forecast": (i, [p, f, sz, i, i, f, sz]),
        "convmotion_stream_create": (i, [p, ctypes.POINTER(p)]),
        "convmotion_stream_free": (None, [p]),
        "convmotion_stream_push": (i, [p, f, sz]),
        "convmotion_stream_ready": (i, [p]),
        "convmotion_stream_forecast": (i, [p, i, f, sz]),
    }
    for name, (restype, argtypes) in signatures.items():
        fn = getattr(lib, name)
        fn.restype, fn.argtypes = restype, argtypes
    return lib


def main(lib_path, model_path):
    lib = bind(lib_path)
    failures = []

    def check(cond, what):
        if not cond:
            failures.append(what)
            print("check failed:", what, "| last error:", lib.convmotion_last_error().decode(), file=sys.stderr)

    model = ctypes.c_void_p()
    check(lib.convmotion_model_load(b"/nonexistent.safetensors", ctypes.byref(model)) == ERROR_FAILED, "missing file")
    check(b"/nonexistent.safetensors" in lib.convmotion_last_error(), "message names the file")
    check(lib.convmotion_model_load(model_path.encode(), ctypes.byref(model)) == OK, "load")
    raw, seed_length = lib.convmotion_model_raw_dim(model), lib.convmotion_model_seed_length(model)
    classes = [lib.convmotion_model_class_name(model, k).decode() for k in range(lib.convmotion_model_num_classes(model))]
    print(f"convmotion {lib.convmotion_version().decode()}: raw_dim {raw}, seed {seed_length}, classes {classes}")

    horizon = max(1, 400 // lib.convmotion_model_frame_ms(model))
    frames = [[0.8 * math.sin(0.05 * t + 0.37 * d) for d in range(raw)] for t in range(seed_length + 5)]
    stream = ctypes.c_void_p()
    check(lib.convmotion_stream_create(model, ctypes.byref(stream)) == OK, "stream create")
    out = (ctypes.c_float * (horizon * raw))()
    check(lib.convmotion_stream_forecast(stream, horizon, out, len(out)) == ERROR_NOT_READY, "not ready")
    for row in frames:
        frame = (ctypes.c_float * raw)(*row)
        check(lib.convmotion_stream_push(stream, frame, raw) == OK, "push")
    check(lib.convmotion_stream_ready(stream) == 1, "ready")
    check(lib.convmotion_stream_push(stream, (ctypes.c_float * raw)(), raw - 1) == ERROR_ARGUMENT, "short frame")
    check(lib.convmotion_stream_forecast(stream, horizon, out, len(out)) == OK, "stream forecast")

    forecaster = ctypes.c_void_p()
    check(lib.convmotion_forecaster_create(model, 1, 1, ctypes.byref(forecaster)) == OK, "forecaster create")
    seed = (ctypes.c_float * (seed_length * raw))(*[v for row in frames[-seed_length:] for v in row])
    batch_out = (ctypes.c_float * (horizon * raw))()
    check(lib.convmotion_forecaster_forecast(forecaster, seed, len(seed), 1, horizon, batch_out, len(batch_out)) == OK,
          "forecast")
    worst = max(abs(a - b) / max(1.0, abs(b)) for a, b in zip(out, batch_out))
    check(worst < 1e-5, f"stream equals forecaster (worst relative difference {worst:.3g})")
    print(f"stream vs forecaster over {horizon} frames: worst relative difference {worst:.3g}")

    lib.convmotion_forecaster_free(forecaster)
    lib.convmotion_stream_free(stream)
    lib.convmotion_model_free(model)
    print("ok" if not failures else f"{len(failures)} checks failed")
    return 0 if not failures else 1


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1], sys.argv[2]))
