# The IR LED board firmware (ATmega328P, 16 MHz).
#   make all     build build/ir-leds.elf and build/ir-leds.hex
#   make size    print flash and RAM use
#   make flash   upload with avrdude (PORT=/dev/ttyACM0 by default)
#   make clean

MCU     ?= atmega328p
F_CPU   ?= 16000000UL
PORT    ?= /dev/ttyACM0
CC      := avr-gcc
OBJCOPY := avr-objcopy
SIZE    := avr-size
AVRDUDE := avrdude

BUILD   := build
TARGET  := $(BUILD)/ir-leds
SRCS    := avr/main.c core/ir_leds_core.c
OBJS    := $(SRCS:%.c=$(BUILD)/%.o)

CFLAGS  := -mmcu=$(MCU) -DF_CPU=$(F_CPU) -Os -std=gnu99 -Wall -Wextra \
           -ffunction-sections -fdata-sections
LDFLAGS := -mmcu=$(MCU) -Wl,--gc-sections

.PHONY: all size flash clean

all: $(TARGET).elf $(TARGET).hex

$(BUILD)/%.o: %.c core/ir_leds_core.h
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c $< -o $@

$(TARGET).elf: $(OBJS)
	$(CC) $(LDFLAGS) $^ -o $@

$(TARGET).hex: $(TARGET).elf
	$(OBJCOPY) -O ihex -R .eeprom $< $@

size: $(TARGET).elf
	$(SIZE) --format=avr --mcu=$(MCU) $<

flash: $(TARGET).hex
	$(AVRDUDE) -c arduino -p m328p -P $(PORT) -b 115200 -U flash:w:$<:i

clean:
	rm -rf $(BUILD)
