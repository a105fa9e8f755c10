# One address for every replica. POST /v1/plan may reach any of them; a job
# lives in the replica that took it, so a client's requests stick to one pod
# (ClientIP affinity, kept longer than FM2COVER_JOB_TTL). Behind an ingress,
# use the ingress's own affinity (ingress.yaml): here every request would
# come from the ingress controller's few addresses.
apiVersion: v1
kind: Service
metadata:
  name: fm2cover
  labels:
    app.kubernetes.io/name: fm2cover
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: fm2cover
  ports:
    - name: http
      port: 80
      targetPort: http
      protocol: TCP
  sessionAffinity: ClientIP
  sessionAffinityConfig:
    clientIP:
      timeoutSeconds: 1800
