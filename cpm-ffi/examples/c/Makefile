# The C example of cpm-ffi: the firmware script (script.c) for a Cortex-M4F
# (QEMU mps2-an386) and a Cortex-M0 (QEMU microbit), linked with the
# staticlib, and the host test. From the repository root:
#
#   cpm-ffi/examples/c/build-libs.sh        # the staticlibs, into target/ffi-lib
#   make -C cpm-ffi/examples/c all          # m4-64 m4-64-all m0-32 m4-64-p8 m0-64-p8 host
#   qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -display none -monitor none \
#       -serial none -semihosting-config enable=on,target=native \
#       -kernel cpm-ffi/examples/c/build/m4-64.elf
#
# The ELFs link only if no panic of the library is reachable (its panic
# handler calls cpm_ffi_error_a_panic_is_reachable, which does not exist).

ROOT := ../../..
TARGET_DIR ?= $(ROOT)/target
FW := $(ROOT)/examples/firmware
OUT ?= build
CROSS ?= arm-none-eabi-
CC_HOST ?= cc

# -ffp-contract=off: no fused multiply-add, so every float operation rounds
# as the Rust script's do (the results are compared bit for bit).
CFLAGS_COMMON := -std=c11 -Wall -Wextra -Werror -Os -g -ffp-contract=off \
	-ffunction-sections -fdata-sections -I../../include
M4 := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
M0 := -mcpu=cortex-m0 -mthumb
LDFLAGS_FW := -nostdlib -Wl,--gc-sections -Wl,-z,noexecstack
LIBS ?= $(TARGET_DIR)/ffi-lib
M4LIB := $(LIBS)/thumbv7em-none-eabihf
M0LIB := $(LIBS)/thumbv6m-none-eabi
LIB_HOST := $(LIBS)/host.a
SRC := cortexm.c script.c

.PHONY: all host clean
all: $(OUT)/m4-64.elf $(OUT)/m4-64-all.elf $(OUT)/m0-32.elf $(OUT)/m4-64-p8.elf $(OUT)/m0-64-p8.elf host
host: $(OUT)/host_test

$(OUT):
	mkdir -p $(OUT)

# fw NAME, core flags, memory layout, defines, library
define fw
$(OUT)/$(1).elf: $(SRC) script.h script_data.h cortexm.ld $(5) $(if $(findstring PREBUILT,$(4)),$(OUT)/sop_values.h) | $(OUT)
	$(CROSS)gcc $(CFLAGS_COMMON) $(2) $(4) -I$(OUT) $(SRC) $(LDFLAGS_FW) \
		-T $(FW)/$(3) -T cortexm.ld $(5) -lgcc -o $$@
endef
# The script's firmwares with the library of their cell types; m4-64-all
# links the library of every cell type (the default features).
$(eval $(call fw,m4-64,$(M4),memory-mps2-an386.x,-DSIDE=64,$(M4LIB)-f32.a))
$(eval $(call fw,m4-64-all,$(M4),memory-mps2-an386.x,-DSIDE=64,$(M4LIB)-all.a))
$(eval $(call fw,m0-32,$(M0),memory-microbit.x,-DSIDE=32,$(M0LIB)-f32.a))
$(eval $(call fw,m4-64-p8,$(M4),memory-mps2-an386.x,-DSIDE=64 -DCELLS_P8 -DPREBUILT_PATTERN,$(M4LIB)-p8.a))
$(eval $(call fw,m0-64-p8,$(M0),memory-microbit.x,-DSIDE=64 -DCELLS_P8 -DPREBUILT_PATTERN,$(M0LIB)-p8.a))

# The host test (and the script at 64 x 64, f32), for valgrind.
$(OUT)/host_test: host_test.c script.c script.h script_data.h $(LIB_HOST) | $(OUT)
	$(CC_HOST) $(CFLAGS_COMMON) -O1 -DSIDE=64 host_test.c script.c $(LIB_HOST) \
		-lm -lpthread -ldl -o $@

# The prebuilt pattern, written by the host test with the library itself.
$(OUT)/sop_values.h: $(OUT)/host_test
	$(OUT)/host_test dump-pattern > $@

clean:
	rm -rf $(OUT)
