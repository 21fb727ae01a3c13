/* STM32F405 entry point: bring up the board, then run the portable core forever. */
#include "clock.h"
#include "device.h"
#include "port.h"

int main(void)
{
    clock_init();
    clock_start_timebase();
    port_init();
    port_watchdog_start();
    device_init();
    for (;;) {
        (void)device_poll();
    }
}
