# Out-of-tree Crazyflie app: the LinMPC-LinGP controller (lingp_mpc_ros issue 14).
# 1. lingp export c --out src/gen          (the generated step, from this package's params/)
# 2. make CRAZYFLIE_BASE=/path/to/crazyflie-firmware
CRAZYFLIE_BASE ?= ../../crazyflie-firmware
OOT_CONFIG := $(PWD)/app-config
EXTRA_CFLAGS += -I$(PWD)/src/gen
include $(CRAZYFLIE_BASE)/tools/make/oot.mk
