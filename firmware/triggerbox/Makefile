# labrig triggerbox firmware (Arduino Uno, ATmega328P @ 16 MHz), plain avr-gcc + avr-libc.
# make            -> triggerbox.elf (for simavr) and triggerbox.hex (for avrdude)
# make flash PORT=/dev/ttyACM0
MCU    ?= atmega328p
F_CPU  ?= 16000000UL
PORT   ?= /dev/ttyACM0
CC      = avr-gcc
OBJCOPY = avr-objcopy
CFLAGS  = -mmcu=$(MCU) -DF_CPU=$(F_CPU) -Os -std=gnu11 -Wall -Wextra -Werror \
          -ffunction-sections -fdata-sections
LDFLAGS = -Wl,--gc-sections

.PHONY: all clean flash size
all: triggerbox.hex triggerbox.eep

triggerbox.elf: triggerbox.c Makefile
	$(CC) $(CFLAGS) $(LDFLAGS) -o $@ $<

triggerbox.hex: triggerbox.elf
	$(OBJCOPY) -O ihex -R .eeprom $< $@

triggerbox.eep: triggerbox.elf
	$(OBJCOPY) -O ihex -j .eeprom --change-section-lma .eeprom=0 $< $@

size: triggerbox.elf
	avr-size $<

flash: triggerbox.hex
	avrdude -p $(MCU) -c arduino -P $(PORT) -b 115200 -D -U flash:w:triggerbox.hex:i

clean:
	rm -f triggerbox.elf triggerbox.hex triggerbox.eep
