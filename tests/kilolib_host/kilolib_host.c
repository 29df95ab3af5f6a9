/*
 * A host test double of the kilolib calls the tlharl Kilobot programs use
 * (written for tlharl; not kilolib). The test drives it through ctypes:
 *
 *   host_boot()             run the program's main(): kilo_init, callbacks, setup
 *   host_tick()             advance kilo_ticks by one and call loop() once
 *   host_deliver(role, mm)  a beacon message heard at mm millimetres
 *   host_set_seed(seed)     the 4 bytes rand_hard() returns (high byte first)
 *
 * and reads back the motors, the LED, how often rand_soft() was called (the
 * learner must not: it has its own generator) and how often estimate_distance()
 * was called, in all and from inside the receive callback (the learner must not:
 * it is soft floating point, too slow for an interrupt); learner_probe.c reads
 * the program's state. estimate_distance returns the millimetres that
 * host_deliver stored in the measurement's high_gain.
 */
#include <stdint.h>
#include <stddef.h>

#include "kilolib.h"

int tl_program_main(void);

volatile uint32_t kilo_ticks;
uint16_t kilo_uid = 1;
uint8_t kilo_turn_left = 71;
uint8_t kilo_turn_right = 72;
uint8_t kilo_straight_left = 73;
uint8_t kilo_straight_right = 74;
message_rx_t kilo_message_rx;
message_tx_t kilo_message_tx;
message_tx_success_t kilo_message_tx_success;

uint8_t host_motor_left, host_motor_right, host_color;
uint32_t host_spinups, host_rand_soft_calls, host_rand_hard_calls;
uint32_t host_estimates, host_estimates_in_rx;
static uint32_t host_seed;
static uint8_t host_in_rx; /* 1 while kilo_message_rx runs (kilolib calls it from an ISR) */
static void (*host_loop)(void);

void kilo_init(void) { kilo_ticks = 0; }

void kilo_start(void (*setup)(void), void (*loop)(void))
{
    host_loop = loop;
    setup();
}

uint8_t estimate_distance(const distance_measurement_t *d)
{
    host_estimates++;
    host_estimates_in_rx += host_in_rx;
    return (uint8_t)d->high_gain;
}

void set_motors(uint8_t left, uint8_t right)
{
    host_motor_left = left;
    host_motor_right = right;
}

void spinup_motors(void)
{
    host_spinups++;
    set_motors(255, 255);
}

void set_color(uint8_t color) { host_color = color; }

uint8_t rand_soft(void)
{
    host_rand_soft_calls++;
    return 0;
}

uint8_t rand_hard(void)
{
    uint8_t b = (uint8_t)(host_seed >> (8 * (3 - host_rand_hard_calls % 4)));
    host_rand_hard_calls++;
    return b;
}

void rand_seed(uint8_t seed) { (void)seed; }

/* any fixed 16-bit checksum will do for the host: the sum of the bytes, rotated */
uint16_t message_crc(const message_t *msg)
{
    const uint8_t *p = (const uint8_t *)msg;
    uint16_t crc = 0xFFFF;
    size_t i;
    for (i = 0; i < offsetof(message_t, crc); i++)
        crc = (uint16_t)(((crc << 3) | (crc >> 13)) ^ p[i]);
    return crc;
}

void host_set_seed(uint32_t seed)
{
    host_seed = seed;
    host_rand_hard_calls = 0;
    host_rand_soft_calls = 0;
}

void host_boot(void)
{
    host_loop = NULL;
    host_spinups = 0;
    host_estimates = host_estimates_in_rx = 0;
    tl_program_main();
}

void host_tick(void)
{
    kilo_ticks++;
    if (host_loop)
        host_loop();
}

void host_deliver(uint8_t role, uint8_t magic, uint8_t mm)
{
    message_t m = {{0}, NORMAL, 0};
    distance_measurement_t d = {0, mm};
    m.data[0] = magic;
    m.data[1] = role;
    m.crc = message_crc(&m);
    if (kilo_message_rx) {
        host_in_rx = 1;
        kilo_message_rx(&m, &d);
        host_in_rx = 0;
    }
}
