# On-chip export of the LinMPC-LinGP step (issue 14): `lingp export c`. The controller itself
# (horizon, model, weights, limits, ADMM settings) comes from params/mpc.yaml.
/onchip_export:
  ros__parameters:
    max_neighbours: 4             # K_MAX: neighbours (LinGP terms, half-spaces) the C step accepts
    ram_budget_bytes: 65536       # static data + reserved stack must fit (STM32F405: 192 KB in all)
    stack_bytes: 4096             # stack reserved by the target build's linker script
    cpu_clock_hz: 168000000       # STM32F405 core clock
    step_rate_hz: 500.0           # the rate the step budget is measured against (attitude loop)
    verify_steps: 200             # closed-loop steps recorded for `lingp export c --verify` (fly.yaml's lower drone)
