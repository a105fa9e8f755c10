# The Redis backend's Service (apply it in place of ../service.yaml): no
# session affinity, since every replica serves every job.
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
  sessionAffinity: None
