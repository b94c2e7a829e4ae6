"""libLLVM discovery: never crash on LLVM 14/15, say what to install, keep scalar_rgb usable."""

import glob
import os
import subprocess
import sys

import pytest

from radiosity.runtime.backend import MIN_LLVM, llvm_version


def test_llvm_version_from_file_names():
    assert llvm_version("/usr/lib/x86_64-linux-gnu/libLLVM-15.so.1") == 15
    assert llvm_version("/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1") == 19
    assert llvm_version("/usr/lib/llvm-17/lib/libLLVM.so") == 17
    assert llvm_version("/opt/homebrew/opt/llvm/lib/libLLVM.19.dylib") == 19
    assert llvm_version("/usr/lib/libfoo.so") is None


def _run(code, env_update):
    env = dict(os.environ)
    env.pop("DRJIT_LIBLLVM_PATH", None)
    env.update(env_update)
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)


BAD = sorted(p for p in glob.glob("/usr/lib/*/libLLVM-1[45].so*") if os.path.isfile(p))


@pytest.mark.skipif(not BAD, reason="no LLVM 14/15 on this machine to misdirect to")
def test_bad_llvm_in_environment_is_replaced_or_refused():
    """DRJIT_LIBLLVM_PATH pointing at LLVM 14/15 never reaches Dr.Jit: a newer one is used, or a clear error."""
    code = (
        "from radiosity.runtime import backend\n"
        "try:\n"
        "    mi = backend.mitsuba('llvm_ad_rgb')\n"
        "    s = mi.load_dict(mi.cornell_box()); import numpy as np\n"
        "    print('OK', backend.configure_llvm(), float(np.array(mi.render(s, spp=1)).mean()) > 0)\n"
        "except backend.BackendError as e:\n"
        "    print('ERR', e)\n"
    )
    r = _run(code, {"DRJIT_LIBLLVM_PATH": BAD[0]})
    assert r.returncode == 0, r.stderr[-2000:]
    out = r.stdout.strip()
    if out.startswith("OK"):
        assert "True" in out and llvm_version(out.split()[1]) >= MIN_LLVM
    else:
        assert "apt-get install -y libllvm19" in out


def test_no_usable_llvm_gives_clear_error_and_scalar_still_works():
    """With no libLLVM >= 16 to be found, LLVM variants raise a clear error and scalar_rgb renders."""
    code = (
        "from radiosity.runtime import backend\n"
        "backend.SEARCH[:] = []\n"
        "try:\n"
        "    backend.mitsuba('llvm_ad_rgb'); print('NO ERROR')\n"
        "except backend.BackendError as e:\n"
        "    print('ERR', e)\n"
        "mi = backend.mitsuba('scalar_rgb')\n"
        "d = mi.cornell_box(); d['sensor']['film']['width'] = 8; d['sensor']['film']['height'] = 8\n"
        "import numpy as np; print('SCALAR', float(np.array(mi.render(mi.load_dict(d), spp=4)).mean()) > 0)\n"
    )
    env = {"DRJIT_LIBLLVM_PATH": BAD[0]} if BAD else {}
    r = _run(code, env)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "ERR" in r.stdout and "libllvm19" in r.stdout
    assert "SCALAR True" in r.stdout
