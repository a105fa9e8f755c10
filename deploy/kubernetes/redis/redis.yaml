# One Redis for the jobs (README "Scale-out"): append-only file every second,
# memory bounded with volatile-ttl so that finished jobs and results (which
# expire) give way first and the queue and live jobs never do. For high
# availability use Sentinel or a managed Redis/Valkey (Redis 7.0 commands only)
# and point FM2COVER_REDIS_URL at it instead.
apiVersion: v1
kind: Service
metadata:
  name: fm2cover-redis
  labels:
    app.kubernetes.io/name: fm2cover-redis
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: fm2cover-redis
  ports:
    - name: redis
      port: 6379
      targetPort: redis
      protocol: TCP
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: fm2cover-redis
  labels:
    app.kubernetes.io/name: fm2cover-redis
spec:
  serviceName: fm2cover-redis
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: fm2cover-redis
  template:
    metadata:
      labels:
        app.kubernetes.io/name: fm2cover-redis
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 999
        fsGroup: 999
      containers:
        - name: redis
          image: redis:7.0.15
          args:
            - --appendonly
            - "yes"
            - --appendfsync
            - everysec
            - --save
            - ""
            - --maxmemory
            - 1536mb
            - --maxmemory-policy
            - volatile-ttl
          ports:
            - name: redis
              containerPort: 6379
          readinessProbe:
            exec:
              command: ["redis-cli", "ping"]
            periodSeconds: 5
          livenessProbe:
            tcpSocket:
              port: redis
            periodSeconds: 10
          resources:
            requests:
              cpu: 250m
              memory: 1Gi
            limits:
              cpu: "1"
              memory: 2Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: data
              mountPath: /data
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 8Gi
