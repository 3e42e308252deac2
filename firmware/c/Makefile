# The C port of the autopilot firmware core.
#
#   make host      build/host/ap_run          the vector runner, gcc -std=c99 -Wall -Wextra -Werror -O2
#   make lib       build/host/libapcore.so    the same core as a shared library (the ctypes harness)
#   make lib-portable                         the same with -DAP_PORTABLE (plain C99 arithmetic paths)
#   make san       build/san/ap_run           runner with -fsanitize=undefined,address (test build)
#   make m4        build/m4/ap_run.elf        Cortex-M4 runner for QEMU mps2-an386 (semihosting)
#   make size      arm-none-eabi-size of the control core's units (flash and RAM) and the heading-control
#                  total (every unit but ap_track.o, NAV, and ap_trial.o, TRIAL)
#   make pil       build/pil/autopilot.elf    the whole node on QEMU mps2-an386 (processor in the loop:
#                                             board/mps2_an386 + board/slcan.c + the application app/)
#   make pil-stub  build/pil/stub.elf         the same board with board/stub_app.c (echo + heartbeat)
#   make slcan-host build/host/libslcan.so   the SLCAN line protocol on the host (its unit tests)
#   make stm32f4   build/stm32f4/autopilot.elf  the same node for an STM32F4 (bxCAN): built, not run
#   make hal       the HAL header (ap_hal.h) compiles for both targets
#   make app-check the application (app/: the whole node around the core) compiles for both targets
#   make app-lib   build/host/libapapp.so: the node on the host test board (app/host/), for the harness
#   make app-size  arm-none-eabi-size of the core and the application's objects on the M4
#   make app-replay-m4  build/m4/app_replay.elf: the node on the M4 (QEMU) replaying frames
#   make fuzz      build/fuzz/fuzz_rx: libFuzzer on the node's receive path (clang; run-fuzz runs it)
#   make all       all of the above;  make clean
#
# The control core is CORE_SRC with ap_core_int.h and ap_fixed.h (+ the generated tables in gen/), a unit per
# module of firmware/core/: ap_core.c (autopilot.py: the step, commands, scheduling, supervision), ap_angle.c,
# ap_pid.c (the paper's law), ap_planned.c (the planned law), ap_track.c (NAV), ap_trial.c (TRIAL),
# ap_config.c (the default configuration, data) and ap_fixed.c (the arithmetic's one copy at -Os).
# ap_record.c, ap_core_records.c and ap_run.c are the test harness around it; m4/ is the board support for QEMU.

CC       ?= gcc
ARM_CC   ?= arm-none-eabi-gcc
ARM_SIZE ?= arm-none-eabi-size
QEMU     ?= qemu-system-arm

WARN     := -std=c99 -Wall -Wextra -Werror -Wshadow -Wconversion -Wsign-conversion -Wstrict-prototypes
CFLAGS_HOST := $(WARN) -O2 -Igen -I.
CFLAGS_SAN  := $(WARN) -O1 -g -fno-omit-frame-pointer -fsanitize=undefined,address \
               -fno-sanitize-recover=all -Igen -I.
CFLAGS_M4   := $(WARN) -mcpu=cortex-m4 -mthumb -O2 -ffunction-sections -fdata-sections -Igen -I. \
               -DAP_TARGET_M4
# The control core on the M4 is built for size (-Os: issue 12's 8 KiB of flash); M4_CORE_OPT=-O2 for speed.
# -fno-reorder-blocks (seafit) with -Os on the three units with the long step functions (M4_SIZE_SRC):
# gcc's block reordering duplicates tails and adds branches to straighten the hot path: heading-control units
# 8,278 -> 8,146 B, no more instructions a step (on ap_fixed.c and ap_angle.c, the helpers, it costs 10-17 a
# step for nothing: +4 B); in the PIL and STM32F4 images (CFLAGS_PIL, one compile) on everything: -192 B.
M4_CORE_OPT ?= -Os
M4_SIZE_FLAGS := -fno-reorder-blocks
M4_SIZE_SRC ?= ap_core.c ap_pid.c ap_planned.c
M4_CORE_FLAGS = $(M4_CORE_OPT) $(if $(filter -Os,$(M4_CORE_OPT)),$(if $(filter $<,$(M4_SIZE_SRC)),$(M4_SIZE_FLAGS)))

CORE_SRC    := ap_core.c ap_angle.c ap_pid.c ap_planned.c ap_track.c ap_trial.c ap_config.c ap_fixed.c
CORE_M4_OBJ := $(patsubst %.c,build/m4/%.o,$(CORE_SRC))
# the heading-control law and its frame: every unit but NAV and TRIAL
HEADING_M4_OBJ := $(filter-out build/m4/ap_track.o build/m4/ap_trial.o,$(CORE_M4_OBJ))
HARNESS_SRC := ap_record.c ap_core_records.c ap_fixed_export.c
HEADERS     := $(wildcard *.h gen/*.h)

.PHONY: all host lib lib-portable san m4 size hal app-check app-lib app-size app-replay-m4 fuzz pil pil-stub \
        slcan-host stm32f4 clean
all: host lib san m4 hal app-check

# the HAL header compiles on its own, for both targets
hal: ap_hal.h $(HEADERS)
	$(CC) $(CFLAGS_HOST) -fsyntax-only -x c ap_hal.h
	$(ARM_CC) $(CFLAGS_M4) -fsyntax-only -x c ap_hal.h

# ---- the application (app/): the whole autopilot node around the core, behind ap_hal.h ----
APP_SRC     := $(wildcard app/*.c)
APP_HEADERS := $(wildcard app/*.h)
app-check: $(APP_SRC) $(APP_HEADERS) $(HEADERS)
	$(CC) $(CFLAGS_HOST) -Iapp -DAP_N0183=1 -fsyntax-only $(APP_SRC) app/host/host_board.c
	$(ARM_CC) $(CFLAGS_M4) -Iapp -fsyntax-only $(APP_SRC)

# the node on the host test board (app/host/): the Python harness's shared library (and `autopilot run
# --firmware c; with the NMEA 0183 input, AP_N0183=1: the boards' images leave it out); with the records'
# descriptors (ap_record.c, ap_core_records.c), so that the Python side packs a bank's configuration for it
# from the library's own layout
APP_LIB_SRC := $(CORE_SRC) $(APP_SRC) app/host/host_board.c ap_record.c ap_core_records.c
app-lib: build/host/libapapp.so
build/host/libapapp.so: $(APP_LIB_SRC) $(APP_HEADERS) $(HEADERS)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS_HOST) -Iapp -DAP_N0183=1 -fPIC -shared $(APP_LIB_SRC) -o $@

# libFuzzer on the receive path (app/fuzz/fuzz_rx.c; firmware/c/run-fuzz runs it): clang's
# -fsanitize=fuzzer,address,undefined; the application's call of ap_step goes through the target's check
FUZZ_CC     ?= clang
FUZZ_FLAGS  := $(WARN) -O1 -g -fno-omit-frame-pointer -fsanitize=fuzzer,address,undefined \
               -fno-sanitize-recover=all -Igen -I. -Iapp -DAP_N0183=1
FUZZ_OTHER  := $(CORE_SRC) $(filter-out app/ap_app.c,$(APP_SRC)) app/host/host_board.c app/fuzz/fuzz_rx.c
fuzz: build/fuzz/fuzz_rx
build/fuzz/fuzz_rx: $(CORE_SRC) $(APP_SRC) app/host/host_board.c app/fuzz/fuzz_rx.c $(APP_HEADERS) $(HEADERS)
	@mkdir -p $(@D)
	$(FUZZ_CC) $(FUZZ_FLAGS) -Dap_step=fuzz_checked_step -c app/ap_app.c -o build/fuzz/ap_app.o
	$(FUZZ_CC) $(FUZZ_FLAGS) $(FUZZ_OTHER) build/fuzz/ap_app.o -o $@

# the application's objects on the M4 (flash and RAM of the node beside the core: make app-size)
APP_M4_OBJ := $(patsubst app/%.c,build/m4/app/%.o,$(APP_SRC))
build/m4/app/%.o: app/%.c $(APP_HEADERS) $(HEADERS)
	@mkdir -p $(@D)
	$(ARM_CC) $(CFLAGS_M4) -Os -fstack-usage -Iapp -c $< -o $@
app-size: $(CORE_M4_OBJ) $(APP_M4_OBJ) build/m4/app_image.elf
	$(ARM_SIZE) -t $(CORE_M4_OBJ) $(APP_M4_OBJ)
	$(ARM_SIZE) build/m4/app_image.elf

# the node on the M4 under QEMU replaying frames (app/m4/replay.c on the host test board's HAL, semihosting):
# the same frames out as on the host, instructions per poll (firmware/hal/c_node.py m4_replay)
app-replay-m4: build/m4/app_replay.elf
build/m4/app/host/host_board.o: app/host/host_board.c $(APP_HEADERS) $(HEADERS)
	@mkdir -p $(@D)
	$(ARM_CC) $(CFLAGS_M4) -Os -Iapp -c $< -o $@
build/m4/app/m4/replay.o: app/m4/replay.c $(APP_HEADERS) $(HEADERS)
	@mkdir -p $(@D)
	$(ARM_CC) $(CFLAGS_M4) -O2 -Iapp -c $< -o $@
build/m4/app_replay.elf: $(CORE_M4_OBJ) $(APP_M4_OBJ) build/m4/app/host/host_board.o build/m4/app/m4/replay.o \
                         build/m4/startup.o m4/link.ld
	$(ARM_CC) -mcpu=cortex-m4 -mthumb -O2 --specs=rdimon.specs -T m4/link.ld -Wl,--gc-sections \
	    $(CORE_M4_OBJ) $(APP_M4_OBJ) build/m4/app/host/host_board.o build/m4/app/m4/replay.o \
	    build/m4/startup.o -o $@

# the whole node linked on the M4 with a board of stubs (app/m4/size_board.c): the image's flash and RAM
# without a board's drivers (C library: newlib nano's memcpy/memset; libgcc's double routines)
build/m4/app_image.elf: $(CORE_M4_OBJ) $(APP_M4_OBJ) build/m4/app/m4/size_board.o m4/link.ld
	$(ARM_CC) -mcpu=cortex-m4 -mthumb -Os -nostartfiles --specs=nano.specs --specs=nosys.specs -T m4/link.ld \
	    -Wl,--gc-sections $(CORE_M4_OBJ) $(APP_M4_OBJ) build/m4/app/m4/size_board.o -o $@

host: build/host/ap_run
lib: build/host/libapcore.so
lib-portable: build/host/libapcore_portable.so
san: build/san/ap_run
m4: build/m4/ap_run.elf

build/host/ap_run: $(CORE_SRC) $(HARNESS_SRC) ap_run.c $(HEADERS)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS_HOST) $(CORE_SRC) $(HARNESS_SRC) ap_run.c -o $@

build/host/libapcore.so: $(CORE_SRC) $(HARNESS_SRC) $(HEADERS)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS_HOST) -fPIC -shared $(CORE_SRC) $(HARNESS_SRC) -o $@

# the same with -DAP_PORTABLE (no compiler builtins, no reliance on >> of negative values)
build/host/libapcore_portable.so: $(CORE_SRC) $(HARNESS_SRC) $(HEADERS)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS_HOST) -DAP_PORTABLE -fPIC -shared $(CORE_SRC) $(HARNESS_SRC) -o $@

build/san/ap_run: $(CORE_SRC) $(HARNESS_SRC) ap_run.c $(HEADERS)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS_SAN) $(CORE_SRC) $(HARNESS_SRC) ap_run.c -o $@

build/m4/%.o: %.c $(HEADERS)
	@mkdir -p $(@D)
	$(ARM_CC) $(CFLAGS_M4) -c $< -o $@

$(CORE_M4_OBJ): build/m4/%.o: %.c $(HEADERS)
	@mkdir -p $(@D)
	$(ARM_CC) $(CFLAGS_M4) $(M4_CORE_FLAGS) -c $< -o $@

build/m4/startup.o: m4/startup.c
	@mkdir -p $(@D)
	$(ARM_CC) $(CFLAGS_M4) -c $< -o $@

M4_OBJ := $(patsubst %.c,build/m4/%.o,$(CORE_SRC) $(HARNESS_SRC) ap_run.c) build/m4/startup.o

build/m4/ap_run.elf: $(M4_OBJ) m4/link.ld
	$(ARM_CC) -mcpu=cortex-m4 -mthumb -O2 --specs=rdimon.specs -T m4/link.ld -Wl,--gc-sections \
	    $(M4_OBJ) -o $@

# ---- processor in the loop: the whole node on a board (docs/porting.md) ----
# No C library startup: each board file holds its vectors and reset; newlib-nano gives memcpy/memset only.
ARM_LD      := -mcpu=cortex-m4 -mthumb -nostartfiles --specs=nano.specs -Wl,--gc-sections
# -fno-tree-loop-distribute-patterns: no loop turned into a call of the C library (a shifting loop into
# newlib's memmove: 254 B of flash for one table insert)
# -flto (pilburst, gcc 12.2's link-time optimisation at -Os; PIL_LTO= without it): the board, the node and the
# core optimised as one program (calls between units inlined or specialised, unused paths dropped): the
# mps2-an386 image 32,944 -> 32,308 B of flash, 8 B less RAM; the outputs the same (firmware/c/run-pil)
PIL_LTO     ?= -flto
# the NMEA 0183 port (UART1 on mps2-an386, the default wiring; pilburst): +2,692 B of flash; PIL_N0183=0 leaves
# it out (the all-NMEA 2000 image: 29,976 B)
PIL_N0183   ?= 1
CFLAGS_PIL  := $(WARN) -mcpu=cortex-m4 -mthumb -Os -ffunction-sections -fdata-sections -Igen -I. -Iboard \
               -Iapp -DAP_TARGET_M4 -fno-tree-loop-distribute-patterns $(M4_SIZE_FLAGS) $(PIL_LTO) \
               -DAP_COUNTER_NAMES=0 -DAP_N0183=$(PIL_N0183)
# the application: firmware/c/app/*.c (APP_SRC: the node) with the control core; the stub without app/
PIL_APP     := $(if $(APP_SRC),$(APP_SRC) $(CORE_SRC),board/stub_app.c)
PIL_HDR     := $(HEADERS) $(wildcard board/*.h app/*.h)
MPS2_SRC    := board/mps2_an386/board.c board/slcan.c
# e.g. PIL_DEFS=-DAP_NO_WFI PIL_OUT=build/pil-spin: a variant of the board in its own folder
PIL_DEFS    ?=
PIL_OUT     ?= build/pil

pil: $(PIL_OUT)/autopilot.elf
slcan-host: build/host/libslcan.so
build/host/libslcan.so: board/slcan.c board/slcan_host.c $(PIL_HDR)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS_HOST) -Iboard -fPIC -shared board/slcan.c board/slcan_host.c -o $@
pil-stub: $(PIL_OUT)/stub.elf
stm32f4: build/stm32f4/autopilot.elf
STM32_SRC   := board/stm32f4/board.c
build/stm32f4/autopilot.elf: $(STM32_SRC) $(APP_SRC) $(CORE_SRC) $(PIL_HDR) board/stm32f4/link.ld
	@mkdir -p $(@D)
	$(ARM_CC) $(CFLAGS_PIL) $(ARM_LD) -T board/stm32f4/link.ld $(STM32_SRC) $(APP_SRC) $(CORE_SRC) -o $@
	$(ARM_SIZE) $@

$(PIL_OUT)/autopilot.elf: $(MPS2_SRC) $(PIL_APP) $(PIL_HDR) board/mps2_an386/link.ld
	@mkdir -p $(@D)
	$(ARM_CC) $(CFLAGS_PIL) $(PIL_DEFS) $(ARM_LD) -T board/mps2_an386/link.ld $(MPS2_SRC) $(PIL_APP) -o $@ \
	    -Wl,-Map,$(@D)/autopilot.map
	$(ARM_SIZE) $@

$(PIL_OUT)/stub.elf: $(MPS2_SRC) board/stub_app.c $(PIL_HDR) board/mps2_an386/link.ld
	@mkdir -p $(@D)
	$(ARM_CC) $(CFLAGS_PIL) $(PIL_DEFS) $(ARM_LD) -T board/mps2_an386/link.ld $(MPS2_SRC) board/stub_app.c -o $@
	$(ARM_SIZE) $@

size: $(CORE_M4_OBJ)
	$(ARM_SIZE) -t $^
	@$(ARM_SIZE) $(HEADING_M4_OBJ) | awk 'NR > 1 { t += $$1; d += $$2; b += $$3 } \
	    END { printf "heading control (all but ap_track.o, ap_trial.o): %d B flash (text %d + data %d), %d B bss\n", t + d, t, d, b }'

clean:
	rm -rf build
