/* A pty of the harness's own for UART0: raw from the start, slave kept open so the
 * line never hangs up between clients, master non-blocking. */
#ifndef PTY_BRIDGE_H
#define PTY_BRIDGE_H

#include <stddef.h>
#include <sys/types.h>

typedef struct {
    int master;
    int slave;
    char path[128];
} pty_bridge_t;

int pty_bridge_open(pty_bridge_t *p);           /* 0 ok, -1 with errno */
ssize_t pty_bridge_read(pty_bridge_t *p, unsigned char *buf, size_t cap); /* 0 when nothing */
ssize_t pty_bridge_write(pty_bridge_t *p, const unsigned char *buf, size_t n);
void pty_bridge_close(pty_bridge_t *p);

#endif
