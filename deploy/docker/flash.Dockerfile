# Flashing the motor board from a container (docs/deploy.md): avrdude and the firmware built from firmware/.
#   make image-flash            (robotstack-flash:<git revision>, FROM the same base as the service image)
#   docker run --rm --device /dev/arduino robotstack-flash            (the stack stopped: the bridge holds the port)
ARG BASE=robotstack-base:bookworm
FROM ${BASE}
LABEL io.robotstack.image="1"
ARG DEBIAN_FRONTEND=noninteractive
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends gcc-avr avr-libc binutils-avr avrdude make \
      python3 >/dev/null && rm -rf /var/lib/apt/lists/*
COPY firmware/ /src/firmware/
RUN make -s -C /src/firmware all && cp /src/firmware/build/robot_board.hex /robot_board.hex
# the Mega 2560's bootloader (stk500v2) at 115200 baud; the device is the udev name of docs/deploy.md
ENTRYPOINT ["avrdude", "-p", "atmega2560", "-c", "wiring", "-P", "/dev/arduino", "-b", "115200", "-D"]
CMD ["-U", "flash:w:/robot_board.hex:i"]
