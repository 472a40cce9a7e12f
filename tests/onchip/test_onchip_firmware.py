"""The Crazyflie app of onchip/crazyflie_app: what can be checked without the firmware tree.

Checked: the app's config switches; controller_lingp.c compiles with arm-none-eabi-gcc and the
issue's Cortex-M4F flags against stand-in headers written from the quoted declarations
(tests/onchip/firmware_stubs: controller.h exactly as quoted, stabilizer_types.h reduced to the
members used), so the signatures match and the file needs no FreeRTOS header; and, built for the
host, it commands the hover force at hover; lingp_link.c compiles against stand-ins of the app
channel's declarations (firmware_stubs/freertos). Not checked: the real firmware headers and build,
the app channel at run time, the motor order on a real Crazyflie.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from lingp_mpc_ros.control import load_mpc_params
from lingp_mpc_ros.control.problem import MpcProblem
from lingp_mpc_ros.onchip.codegen import export_c
from lingp_mpc_ros.onchip.host import require_tool
from lingp_mpc_ros.onchip.onchip_params import load_onchip_params
from lingp_mpc_ros.onchip.target import TARGET_CFLAGS

ROOT = Path(__file__).resolve().parents[2]
APP = ROOT / "onchip" / "crazyflie_app"
STUBS = Path(__file__).resolve().parent / "firmware_stubs"


@pytest.fixture(scope="module")
def gen(tmp_path_factory):
    out = tmp_path_factory.mktemp("fw") / "gen"
    export_c(out, load_mpc_params(), load_onchip_params())
    return out


def test_app_config_enables_the_app_and_the_oot_controller():
    lines = (APP / "app-config").read_text().split()
    assert "CONFIG_APP_ENABLE=y" in lines and "CONFIG_CONTROLLER_OOT=y" in lines
    assert "controller_lingp.o" in (APP / "src" / "Kbuild").read_text()


def test_controller_compiles_for_cortex_m4f_against_the_quoted_declarations(gen, tmp_path):
    gcc = require_tool("arm-none-eabi-gcc", "gcc-arm-none-eabi")
    src = APP / "src" / "controller_lingp.c"
    assert "#include \"FreeRTOS" not in src.read_text() and "xTask" not in src.read_text()
    cmd = [gcc, *TARGET_CFLAGS, "-Wmissing-prototypes", "-I", str(STUBS), "-I", str(gen), "-I", str(APP / "src"),
           "-c", "-o", str(tmp_path / "controller_lingp.o"), str(src)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_link_compiles_for_cortex_m4f_against_app_channel_stand_ins(tmp_path):
    gcc = require_tool("arm-none-eabi-gcc", "gcc-arm-none-eabi")
    cmd = [gcc, *TARGET_CFLAGS, "-Wmissing-prototypes", "-I", str(STUBS / "freertos"), "-I", str(APP / "src"),
           "-c", "-o", str(tmp_path / "lingp_link.o"), str(APP / "src" / "lingp_link.c")]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_controller_commands_hover_at_hover(gen, tmp_path):
    cc = require_tool("cc", "gcc")
    exe = tmp_path / "hover"
    cmd = [cc, "-std=c99", "-O2", "-Wall", "-Werror", "-I", str(STUBS), "-I", str(gen), "-I", str(APP / "src"),
           "-o", str(exe), str(STUBS / "hover_main.c"), str(APP / "src" / "controller_lingp.c"),
           str(gen / "lingp_mpc.c"), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()
    problem = MpcProblem(load_mpc_params())
    hover = 1.0 / (1.0 + problem.u_hi)  # hover u_sq over the maximum u_sq
    assert int(out[0]) == 2  # controlModeForce
    # Zero error and no disturbance: the QP's optimum is hover, up to the ADMM tolerance 1e-4.
    assert [float(v) for v in out[1:]] == pytest.approx([hover] * 4, abs=1e-3)
