# ttw REST service: builds the package (wheel, non-editable) and runs `ttw serve`.
#   docker build -t ttw .
#   docker run -p 8000:8000 -v ttw-data:/data ttw
# Idle keep-alive is 75 s (TTW_KEEP_ALIVE_S), above common clients' 5-60 s, so reused connections
# are never reset by the server's idle timeout. Data (SQLite file, unless TTW_DATABASE_URL points elsewhere) lives in the /data volume.
# PostgreSQL: -e TTW_DATABASE_URL=postgresql+psycopg://user:password@host/db (the driver is installed).
# Long jobs run on a Dask LocalCluster inside the container (one worker process per CPU), or on the
# cluster at -e TTW_DASK_SCHEDULER=tcp://scheduler:8786 (its workers need this package and the database).

FROM python:3.11-slim AS build
WORKDIR /src
COPY pyproject.toml README.md ./
COPY ttw_core ./ttw_core
COPY app ./app
COPY migrations ./migrations
RUN pip wheel --no-cache-dir --no-deps --wheel-dir /wheels .

FROM python:3.11-slim
ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    TTW_DATA_DIR=/data \
    TTW_HOST=0.0.0.0 \
    TTW_PORT=8000 \
    TTW_KEEP_ALIVE_S=75
COPY --from=build /wheels /wheels
RUN pip install --no-cache-dir "$(ls /wheels/ttw-*.whl)[app,postgres]" \
    && rm -rf /wheels \
    && useradd --system --uid 10001 --home-dir /data ttw \
    && mkdir -p /data && chown ttw /data
USER ttw
WORKDIR /data
VOLUME ["/data"]
EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s \
    CMD python -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/v1/health', timeout=4)"
CMD ["ttw", "serve"]
