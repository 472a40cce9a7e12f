/* Minimal STM32F405 memory map for the bare-metal check under QEMU's netduinoplus2 board:
 * 1 MB flash, 128 KB SRAM (SRAM1 + SRAM2; the 64 KB CCM is not used). The stack is a reserved
 * region of STACK_BYTES (passed with -Wl,--defsym) at the top of .bss, so the RAM figure
 * (.data + .bss) includes it. */
ENTRY(Reset_Handler)

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}

SECTIONS
{
    .isr_vector : { KEEP(*(.isr_vector)) } > FLASH
    .text : { *(.text*) *(.rodata*) KEEP(*(.init)) KEEP(*(.fini)) . = ALIGN(4); } > FLASH
    .ARM.exidx : { *(.ARM.exidx*) } > FLASH
    .init_array : { __init_array_start = .; KEEP(*(.init_array*)) __init_array_end = .; } > FLASH
    _sidata = LOADADDR(.data);
    .data : { _sdata = .; *(.data*) . = ALIGN(4); _edata = .; } > RAM AT > FLASH
    .bss (NOLOAD) : { _sbss = .; *(.bss*) *(COMMON) . = ALIGN(8); _ebss = .; } > RAM
    .stack (NOLOAD) : { . = ALIGN(8); _sstack = .; . = . + STACK_BYTES; _estack = .; } > RAM
    /* newlib's heap (semihosting buffers) starts here */
    end = .;
    _end = .;
}
