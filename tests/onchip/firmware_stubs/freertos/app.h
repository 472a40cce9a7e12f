/* Stand-in for crazyflie-firmware app.h: the app entry point. */
#ifndef APP_H_
#define APP_H_
void appMain(void);
#endif
