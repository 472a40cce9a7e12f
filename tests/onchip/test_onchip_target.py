"""The exported step built for the Cortex-M4F and run under QEMU's STM32F405 (netduinoplus2).

Needs gcc-arm-none-eabi, libnewlib-arm-none-eabi and qemu-system-arm (tools/install_toolchain.sh,
run by .ci/run): a missing tool fails with the line saying which package to install.
"""

from __future__ import annotations

import pytest

from lingp_mpc_ros.control import load_mpc_params
from lingp_mpc_ros.onchip.codegen import export_c, static_ram_bytes
from lingp_mpc_ros.onchip.onchip_params import load_onchip_params
from lingp_mpc_ros.onchip.target import verify


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    out = tmp_path_factory.mktemp("onchip") / "n10"
    params, onchip = load_mpc_params(), load_onchip_params()
    export_c(out, params, onchip, horizon=10)
    return verify(out, params, onchip)


def test_target_agrees_with_python_and_host(figures):
    # float32 against float64, both at the ADMM tolerance 1e-4 (see the host test); the target
    # fuses multiply-adds, the host does not, so host and target differ by rounding only.
    agreement = figures["agreement_rel_hover"]
    assert agreement["target"] <= 1e-3 and agreement["host"] <= 1e-3 and agreement["host_vs_target"] <= 1e-3
    assert figures["converged_fraction"] == 1.0


def test_instruction_clock_and_budgets(figures):
    onchip = load_onchip_params()
    clock = figures["instruction_clock"]
    # Independent truth: -icount shift=0 is 1 ns per instruction and SysTick counts the core
    # clock, so one tick is 1e9 / cpu_clock_hz instructions.
    assert clock["instructions_per_tick"] == pytest.approx(1e9 / onchip.cpu_clock_hz, rel=1e-3)
    assert 0 < figures["instructions_per_step_median"] <= figures["instructions_per_step_max"]
    ram = figures["ram_detail"]
    # The generator's RAM estimate (its budget check) is not below what the compiler allocated.
    assert ram["data"] + ram["bss"] <= static_ram_bytes(10, onchip.max_neighbours)
    assert 0 < ram["stack_bound_of_the_step"] <= ram["stack_reserved"]
    assert figures["ram_bytes"] <= onchip.ram_budget_bytes
    assert figures["flash_bytes"] > 0 and figures["target_elf"].endswith(".elf")
