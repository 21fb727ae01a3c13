/*
 * Reset handler and vector table. Interrupt handlers the port does not define fall into
 * Default_Handler, which spins until the watchdog resets the chip.
 */
#include <stdint.h>
#include <string.h>

#include "regs.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
int main(void);

void Reset_Handler(void);
void Default_Handler(void);

void Default_Handler(void)
{
    for (;;) {
        /* no recovery from an unexpected fault: the IWDG resets the chip */
    }
}

#define WEAK_ALIAS __attribute__((weak, alias("Default_Handler")))
void NMI_Handler(void) WEAK_ALIAS;
void HardFault_Handler(void) WEAK_ALIAS;
void MemManage_Handler(void) WEAK_ALIAS;
void BusFault_Handler(void) WEAK_ALIAS;
void UsageFault_Handler(void) WEAK_ALIAS;
void SVC_Handler(void) WEAK_ALIAS;
void DebugMon_Handler(void) WEAK_ALIAS;
void PendSV_Handler(void) WEAK_ALIAS;
void SysTick_Handler(void) WEAK_ALIAS;
void USART1_IRQHandler(void) WEAK_ALIAS;
void USART2_IRQHandler(void) WEAK_ALIAS;
void USART3_IRQHandler(void) WEAK_ALIAS;
void UART4_IRQHandler(void) WEAK_ALIAS;
void UART5_IRQHandler(void) WEAK_ALIAS;
void USART6_IRQHandler(void) WEAK_ALIAS;

typedef void (*vector_t)(void);

#define IRQ(n) [16u + (n)]
/* Every IRQ slot first gets Default_Handler, then the ones the port serves are named:
 * a stray interrupt then lands somewhere defined instead of at address 0. */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Woverride-init"
__attribute__((section(".isr_vector"), used)) static const vector_t vectors[16u + NUM_IRQS] = {
    [2 ... 16u + NUM_IRQS - 1u] = Default_Handler,
    [0] = (vector_t)(uintptr_t)&_estack,
    [1] = Reset_Handler,
    [2] = NMI_Handler,
    [3] = HardFault_Handler,
    [4] = MemManage_Handler,
    [5] = BusFault_Handler,
    [6] = UsageFault_Handler,
    [7] = 0,
    [8] = 0,
    [9] = 0,
    [10] = 0,
    [11] = SVC_Handler,
    [12] = DebugMon_Handler,
    [13] = 0,
    [14] = PendSV_Handler,
    [15] = SysTick_Handler,
    IRQ(IRQ_USART1) = USART1_IRQHandler,
    IRQ(IRQ_USART2) = USART2_IRQHandler,
    IRQ(IRQ_USART3) = USART3_IRQHandler,
    IRQ(IRQ_UART4) = UART4_IRQHandler,
    IRQ(IRQ_UART5) = UART5_IRQHandler,
    IRQ(IRQ_USART6) = USART6_IRQHandler,
};
#pragma GCC diagnostic pop

void Reset_Handler(void)
{
    /* FPU on before any code that might use it (the build is hard-float). */
    SCB_CPACR |= 0xFu << 20;
    __asm__ volatile("dsb\n isb" ::: "memory");
    SCB_VTOR = (uint32_t)(uintptr_t)vectors;
    memcpy(&_sdata, &_sidata, (size_t)((uintptr_t)&_edata - (uintptr_t)&_sdata));
    memset(&_sbss, 0, (size_t)((uintptr_t)&_ebss - (uintptr_t)&_sbss));
    (void)main();
    Default_Handler();
}
