/* Stand-in for crazyflie-firmware stabilizer_types.h, reduced to the members the controller uses
 * (names as in the firmware; written here, not copied: layouts and the other members differ). */
#ifndef STABILIZER_TYPES_H_
#define STABILIZER_TYPES_H_
#include <stdint.h>
#define STABILIZER_NR_OF_MOTORS 4
#define RATE_MAIN_LOOP 1000
#define RATE_DO_EXECUTE(RATE_HZ, TICK) ((TICK % (RATE_MAIN_LOOP / RATE_HZ)) == 0)
typedef uint32_t stabilizerStep_t;
typedef struct { uint32_t timestamp; float x, y, z; } vec3_t;
typedef vec3_t point_t;
typedef vec3_t velocity_t;
typedef vec3_t acc_t;
typedef struct { uint32_t timestamp; float roll, pitch, yaw; } attitude_t;
typedef union { struct { float x, y, z; }; float axis[3]; } Axis3f;
typedef struct { Axis3f acc; Axis3f gyro; } sensorData_t;
typedef struct { attitude_t attitude; point_t position; velocity_t velocity; acc_t acc; } state_t;
typedef struct { point_t position; velocity_t velocity; acc_t acceleration; } setpoint_t;
typedef enum { controlModeLegacy = 0, controlModeForceTorque, controlModeForce } control_mode_t;
typedef struct {
    union {
        struct { int16_t roll, pitch, yaw; float thrust; };
        float normalizedForces[STABILIZER_NR_OF_MOTORS];
    };
    control_mode_t controlMode;
} control_t;
#endif
