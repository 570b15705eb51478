# The quickstart in a container: `docker build -t activeview . && docker run --rm activeview`.
# Keep in step with the Makefile: the image runs the same `make quickstart`.
FROM python:3.11-slim-bookworm

RUN apt-get update \
    && apt-get install -y --no-install-recommends make libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1 \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /opt/activeview
COPY pyproject.toml README.md Makefile ./
COPY scripts ./scripts
COPY src ./src
COPY configs ./configs
RUN make setup PYTHON=python3

CMD ["make", "quickstart"]
