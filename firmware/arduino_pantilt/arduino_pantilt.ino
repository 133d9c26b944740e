// APES pan-tilt head: Arduino Uno + Arduino Motor Shield R3.
// Channel A = pan, channel B = tilt. Pots on A2 (pan) / A3 (tilt).
// All logic lives in src/pantilt_core.c (host-tested); this file only
// touches the hardware. Protocol and timing: see README.md.
//
// Timing: Timer1 ticks at 1 kHz. Its ISR starts an ADC chain (pan pot,
// tilt pot, one current channel); the ADC ISR steps through the chain and
// flags the sample set complete. loop() runs one control step per
// completed set. So sampling instants are hardware-timed (no jitter from
// whatever loop() was doing), the CPU sleeps during the ~330 us of
// conversions, and both ISRs stay a few microseconds long.
#include <avr/sleep.h>
#include "src/pantilt_core.h"

// Motor Shield R3 pin map.
static const uint8_t DIR_PIN[2] = {12, 13};
static const uint8_t PWM_PIN[2] = {3, 11};    // Timer2 OC2B / OC2A (490 Hz)
static const uint8_t BRAKE_PIN[2] = {9, 8};
// ADC mux channels: pots A2 (pan), A3 (tilt); sense A0 (pan), A1 (tilt).
static const uint8_t POT_CH[2] = {2, 3};
static const uint8_t SENSE_CH[2] = {0, 1};

static pt_t g_pt;
static volatile uint32_t g_ticks;        // 1 ms ticks from Timer1
static volatile uint32_t g_sample_tick;  // tick whose ADC chain completed
static volatile uint16_t g_raw[3];       // pot pan, pot tilt, current (alternating)
static volatile uint8_t g_seq;
static uint32_t g_last_tick;

static inline void adc_start(uint8_t ch) {
  ADMUX = _BV(REFS0) | ch;  // AVCC reference
  ADCSRA |= _BV(ADSC);
}

ISR(TIMER1_COMPA_vect) {
  g_ticks++;
  g_seq = 0;
  adc_start(POT_CH[0]);
}

ISR(ADC_vect) {
  uint8_t s = g_seq;
  g_raw[s] = ADC;
  g_seq = ++s;
  if (s == 1)
    adc_start(POT_CH[1]);
  else if (s == 2)
    adc_start(SENSE_CH[g_ticks & 1]);  // each current channel at 500 Hz
  else
    g_sample_tick = g_ticks;
}

static void drive(uint8_t i, const pt_drive_t *d) {
  if (d->brake) {
    // BRAKE high + enable high shorts the winding: dynamic braking.
    digitalWrite(BRAKE_PIN[i], HIGH);
    analogWrite(PWM_PIN[i], 255);
  } else {
    digitalWrite(BRAKE_PIN[i], LOW);
    digitalWrite(DIR_PIN[i], d->pwm >= 0 ? HIGH : LOW);
    analogWrite(PWM_PIN[i], d->pwm >= 0 ? d->pwm : -d->pwm);
  }
}

void setup() {
  for (uint8_t i = 0; i < 2; i++) {
    pinMode(DIR_PIN[i], OUTPUT);
    pinMode(PWM_PIN[i], OUTPUT);
    pinMode(BRAKE_PIN[i], OUTPUT);
    digitalWrite(BRAKE_PIN[i], HIGH);  // braked until the first control step
  }
  Serial.begin(115200);
  pt_init(&g_pt);
  set_sleep_mode(SLEEP_MODE_IDLE);

  noInterrupts();
  // ADC: enabled, interrupt on completion, /128 -> 125 kHz, 104 us/conversion.
  ADCSRA = _BV(ADEN) | _BV(ADIE) | _BV(ADPS2) | _BV(ADPS1) | _BV(ADPS0);
  // Timer1 CTC, /64, TOP 249 -> 16 MHz / 64 / 250 = 1000 Hz.
  // Timer0 (millis) and Timer2 (PWM on 3/11) are left as the core set them.
  TCCR1A = 0;
  TCCR1B = 0;
  TCNT1 = 0;
  OCR1A = 249;
  TCCR1B = _BV(WGM12) | _BV(CS11) | _BV(CS10);
  TIMSK1 = _BV(OCIE1A);
  g_last_tick = g_sample_tick = g_ticks;
  interrupts();
}

void loop() {
  uint32_t t;
  pt_inputs_t in;
  noInterrupts();
  t = g_sample_tick;
  in.pot[0] = g_raw[0];
  in.pot[1] = g_raw[1];
  uint16_t cur = g_raw[2];
  interrupts();

  if (t != g_last_tick) {
    uint32_t missed = t - g_last_tick - 1;
    g_last_tick = t;
    uint8_t ch = (uint8_t)(t & 1);
    in.cur[ch] = cur;
    in.cur[ch ^ 1] = 0;
    in.cur_valid = (uint8_t)(1u << ch);
    pt_drive_t out[2];
    pt_step(&g_pt, t, missed, &in, out);
    drive(0, &out[0]);
    drive(1, &out[1]);
    // Time from the sample's tick to the end of its step (sampling ~330 us
    // + waiting + control + telemetry). The step only overruns if it ends
    // after the next sample set is ready (~1330 us).
    noInterrupts();
    uint16_t tc = TCNT1;
    uint32_t now = g_ticks;
    if ((TIFR1 & _BV(OCF1A)) && tc < 125) now++;  // tick pending inside this window
    interrupts();
    pt_note_busy(&g_pt, (uint16_t)((now - t) * 1000u + tc * 4u));
  }

  while (Serial.available() > 0)
    pt_rx_byte(&g_pt, (uint8_t)Serial.read());

  uint8_t c;
  while (Serial.availableForWrite() > 0 && pt_tx_pop(&g_pt, &c))
    Serial.write(c);

  // Idle until the next interrupt (tick, ADC, UART byte in/out). Check and
  // sleep are atomic: the instruction after sei (sleep) runs before any ISR.
  noInterrupts();
  if (g_sample_tick == g_last_tick && Serial.available() == 0 &&
      (pt_tx_empty(&g_pt) || Serial.availableForWrite() == 0)) {
    sleep_enable();
    interrupts();
    sleep_cpu();
    sleep_disable();
  }
  interrupts();
}
