#define _GNU_SOURCE
#include "pty_bridge.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

int pty_bridge_open(pty_bridge_t *p)
{
    p->master = posix_openpt(O_RDWR | O_NOCTTY);
    if (p->master < 0) return -1;
    if (grantpt(p->master) != 0 || unlockpt(p->master) != 0) return -1;
    const char *name = ptsname(p->master);
    if (!name) return -1;
    snprintf(p->path, sizeof p->path, "%s", name);
    /* Keep our own slave fd: with no slave open, writes to the master fail with EIO
     * and a client's close would hang the line up. */
    p->slave = open(p->path, O_RDWR | O_NOCTTY);
    if (p->slave < 0) return -1;
    struct termios t;
    if (tcgetattr(p->slave, &t) != 0) return -1;
    cfmakeraw(&t); /* at once: no echo, no CR/LF mapping of binary frames */
    cfsetispeed(&t, B115200);
    cfsetospeed(&t, B115200);
    if (tcsetattr(p->slave, TCSANOW, &t) != 0) return -1;
    int fl = fcntl(p->master, F_GETFL);
    if (fl < 0 || fcntl(p->master, F_SETFL, fl | O_NONBLOCK) != 0) return -1;
    return 0;
}

ssize_t pty_bridge_read(pty_bridge_t *p, unsigned char *buf, size_t cap)
{
    ssize_t n = read(p->master, buf, cap);
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EIO)) return 0;
    return n;
}

ssize_t pty_bridge_write(pty_bridge_t *p, const unsigned char *buf, size_t n)
{
    ssize_t w = write(p->master, buf, n);
    if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return 0;
    return w;
}

void pty_bridge_close(pty_bridge_t *p)
{
    if (p->slave >= 0) close(p->slave);
    if (p->master >= 0) close(p->master);
    p->slave = p->master = -1;
}
