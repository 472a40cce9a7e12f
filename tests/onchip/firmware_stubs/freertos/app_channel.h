/* Stand-in for crazyflie-firmware app_channel.h: the receive call and its constants. */
#ifndef APP_CHANNEL_H_
#define APP_CHANNEL_H_
#include <stddef.h>
#define APPCHANNEL_WAIT_FOREVER (-1)
#define APPCHANNEL_MTU (31)
size_t appchannelReceiveDataPacket(void *buffer, size_t max_length, int timeout_ms);
#endif
