# The service: stateless apart from the jobs each replica keeps in memory
# (README "## Deploy", scale-out). Build and push the image first:
#   docker build -t REGISTRY/fm2cover:0.1.0 . && docker push REGISTRY/fm2cover:0.1.0
apiVersion: apps/v1
kind: Deployment
metadata:
  name: fm2cover
  labels:
    app.kubernetes.io/name: fm2cover
spec:
  # The HorizontalPodAutoscaler owns the count from here on.
  replicas: 2
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: fm2cover
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: fm2cover
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8080"
        prometheus.io/path: /metrics
    spec:
      automountServiceAccountToken: false
      # SIGTERM drains: /readyz turns 503, queued and running plans get
      # FM2COVER_SHUTDOWN_GRACE (30 s) to finish; this leaves room for it.
      terminationGracePeriodSeconds: 45
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: fm2cover
          image: fm2cover:0.1.0
          imagePullPolicy: IfNotPresent
          args: ["serve"]
          ports:
            - name: http
              containerPort: 8080
              protocol: TCP
          envFrom:
            - configMapRef:
                name: fm2cover
          env:
            # The pod's name as the replica id, in every job and in the
            # X-Fm2cover-Replica header.
            - name: FM2COVER_REPLICA_ID
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
            # Optional bearer token on /v1 routes, from a Secret you create:
            #   kubectl create secret generic fm2cover --from-literal=token=...
            - name: FM2COVER_TOKEN
              valueFrom:
                secretKeyRef:
                  name: fm2cover
                  key: token
                  optional: true
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 2Gi
          startupProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 1
            failureThreshold: 30
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 2
          lifecycle:
            # Let the endpoints drop this pod before the drain starts.
            preStop:
              sleep:
                seconds: 5
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            runAsNonRoot: true
            capabilities:
              drop: ["ALL"]
