# Motor board firmware (ATmega2560, 16 MHz, bare avr-libc) and its host-side builds.
#   make all        ELF + HEX for the board, with flash/RAM use against the Mega's budget
#   make host-test  GoogleTest suite of the hardware-independent core (ASan + UBSan)
#   make harness    simavr firmware-in-the-loop harness (build/fw_harness)
#   make standin    libboardcore.so: the same core for a Python stand-in over ctypes
#   make fixtures   regenerate fixtures/*.bin + fixtures.json (tests read the committed files)
# Outputs go to build/ (git-ignored).

BUILD := build
MCU := atmega2560
F_CPU := 16000000UL
FLASH_BYTES := 262144
RAM_BYTES := 8192
PYTHON ?= python3

CORE_SRC := core/crc16.c core/cobs.c core/robot_protocol.c core/frame_reader.c \
            core/pid.c core/kinematics.c core/board_core.c
AVR_SRC := $(CORE_SRC) src/main.c src/clock.c src/uart.c src/encoders.c src/motors.c \
           src/adc.c src/imu.c
TEST_SRC := $(wildcard test/*.cpp)
HEADERS := $(wildcard include/*.h src/*.h)

AVR_CC := avr-gcc
AVR_CFLAGS := -mmcu=$(MCU) -DF_CPU=$(F_CPU) -Os -std=gnu11 -Wall -Wextra -Werror \
              -ffunction-sections -fdata-sections -Iinclude -Isrc
AVR_LDFLAGS := -mmcu=$(MCU) -Wl,--gc-sections -lm

HOST_CC := gcc
HOST_CXX := g++
SAN := -fsanitize=address,undefined -fno-sanitize-recover=all
HOST_CFLAGS := -std=c11 -O1 -g -Wall -Wextra -Werror -Iinclude
HOST_CXXFLAGS := -std=c++17 -O1 -g -Wall -Wextra -Werror -Iinclude -DFIXTURE_DIR='"$(CURDIR)/fixtures"'

ELF := $(BUILD)/robot_board.elf
HEX := $(BUILD)/robot_board.hex
HARNESS := $(BUILD)/fw_harness
STANDIN := $(BUILD)/libboardcore.so
HOST_TEST := $(BUILD)/host_tests

.PHONY: all host-test harness standin fixtures clean size

all: $(HEX) size

$(ELF): $(AVR_SRC) $(HEADERS) Makefile
	@mkdir -p $(BUILD)
	$(AVR_CC) $(AVR_CFLAGS) $(AVR_SRC) -o $@ $(AVR_LDFLAGS)

$(HEX): $(ELF)
	avr-objcopy -O ihex -R .eeprom $< $@

# avr-size -A: flash = .text + .data, RAM = .data + .bss (stack and heap come on top).
size: $(ELF)
	@avr-size $(ELF)
	@avr-size -A $(ELF) | awk -v fl=$(FLASH_BYTES) -v rl=$(RAM_BYTES) ' \
	  $$1==".text"{t=$$2} $$1==".data"{d=$$2} $$1==".bss"{b=$$2} \
	  END{ f=t+d; r=d+b; \
	    printf "flash: %d / %d bytes (%.1f%%)\n", f, fl, 100*f/fl; \
	    printf "RAM (static .data+.bss): %d / %d bytes (%.1f%%)\n", r, rl, 100*r/rl; \
	    if (f < 0.75*fl && r < 0.75*rl) print "fits with margin: yes (flash < 75% and static RAM < 75%, rest for stack)"; \
	    else { print "fits with margin: NO"; exit 1 } }'

# One object per source so `make -j host-test` compiles the (slow, sanitized) tests in parallel.
HOST_OBJ := $(patsubst core/%.c,$(BUILD)/host/%.o,$(CORE_SRC))
TEST_OBJ := $(patsubst test/%.cpp,$(BUILD)/host/%.o,$(TEST_SRC))

$(BUILD)/host/%.o: core/%.c $(HEADERS) Makefile
	@mkdir -p $(BUILD)/host
	$(HOST_CC) $(HOST_CFLAGS) $(SAN) -c $< -o $@

$(BUILD)/host/%.o: test/%.cpp $(HEADERS) test/plant.h Makefile
	@mkdir -p $(BUILD)/host
	$(HOST_CXX) $(HOST_CXXFLAGS) $(SAN) -c $< -o $@

$(HOST_TEST): $(HOST_OBJ) $(TEST_OBJ)
	$(HOST_CXX) $(SAN) $^ -o $@ -lgtest -lgtest_main -pthread

host-test: $(HOST_TEST) $(STANDIN)
	$(HOST_TEST)

$(HARNESS): sim/harness.c sim/motor_model.c sim/motor_model.h sim/pty_bridge.c sim/pty_bridge.h Makefile
	@mkdir -p $(BUILD)
	$(HOST_CC) -std=gnu11 -O2 -Wall -Wextra -Werror $$(pkg-config --cflags simavr simavrparts) \
	  sim/harness.c sim/motor_model.c sim/pty_bridge.c -o $@ $$(pkg-config --libs simavrparts simavr) -lm -lutil

harness: $(HARNESS)

$(STANDIN): $(CORE_SRC) core/standin.c $(HEADERS) Makefile
	@mkdir -p $(BUILD)
	$(HOST_CC) $(HOST_CFLAGS) -O2 -fPIC -shared $(CORE_SRC) core/standin.c -o $@ -lm

standin: $(STANDIN)

fixtures:
	$(PYTHON) fixtures/gen_fixtures.py

clean:
	rm -rf $(BUILD)
